"""Long fuzz run of the FBA bitstream reader (mpeg4fa.fba): mutations of valid streams (bit flips, byte
changes, cuts, inserted/deleted runs, spliced start codes), each read with the compiled kernel (when built)
and with the pure-Python path.  A *crash* is any exception other than an Mpeg4faError subclass, or the two
paths disagreeing (the stream, or the error message and offset).

Run: ``python benchmarks/fuzz_fba.py [--n N] [--seconds S] [--seed K]`` (default: 50 s).  Exit status 1 when
there was a crash.  The issue's goal is >= 1M inputs with 0 crashes (``--seconds`` long enough for it).
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa.errors import Mpeg4faError  # noqa: E402
from mpeg4fa.fba import read_fba  # noqa: E402
from mpeg4fa.testing.fuzz_fba import mutate, seeds  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import record  # noqa: E402


def outcome(data: bytes, kernel: bool):
    try:
        s = read_fba(data, kernel=kernel, range_check="lenient")
    except Mpeg4faError as exc:
        return ("error", type(exc).__name__, str(exc), getattr(exc, "byte_offset", None))
    return ("ok", s.frame_numbers.tolist(), s.values.tobytes(), s.viseme.tobytes(), s.expression.tobytes())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None, help="number of inputs (default: until --seconds)")
    ap.add_argument("--seconds", type=float, default=None, help="time budget (default 50 s when --n is not given)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    seconds = args.seconds if args.seconds is not None else (None if args.n else 50.0)
    rng = np.random.default_rng(args.seed)
    pool = seeds()
    crashes: list[str] = []
    tried = 0
    kinds: dict[str, int] = {}
    t0 = time.perf_counter()
    while (args.n is None or tried < args.n) and (seconds is None or time.perf_counter() - t0 < seconds):
        data = mutate(pool[int(rng.integers(len(pool)))], rng)
        if rng.random() < 0.3:
            data = mutate(data, rng)
        tried += 1
        try:
            a = outcome(data, True)
            b = outcome(data, False)
        except Exception:  # noqa: BLE001 - a crash is what we look for
            crashes.append(f"{data.hex()}\n{traceback.format_exc()}")
            continue
        if a != b:
            crashes.append(f"{data.hex()}\nkernel and Python paths differ: {a[:2]} vs {b[:2]}")
        kinds[a[1] if a[0] == "error" else "ok"] = kinds.get(a[1] if a[0] == "error" else "ok", 0) + 1
    dt = time.perf_counter() - t0
    print(f"fuzz_fba: {tried} inputs in {dt:.1f} s ({tried / dt:.0f}/s, each through both paths), seed "
          f"{args.seed}: {len(crashes)} crashes; outcomes {dict(sorted(kinds.items()))}")
    record("fuzz_fba", "bitstream mutations, kernel vs Python path: crashes", len(crashes), "", goal="== 0",
           detail=f"{tried:,} inputs in {dt:.0f} s, {tried / dt:.0f}/s through both paths, seed {args.seed}")
    for rep in crashes[:3]:
        print("-" * 72)
        print(rep[:4000])
    return 1 if crashes else 0


if __name__ == "__main__":
    sys.exit(main())
