"""Long fuzz run of the .fap reader (mpeg4fa.fap): mutated dialect files (bytes, tokens, lines) through both
the vectorised and the reference path.  A *crash* is any exception other than an Mpeg4faError subclass, or
the two paths disagreeing (streams, warnings or error positions).

Run: ``python benchmarks/fuzz_fap.py [--n N] [--seconds S] [--seed K]`` (default: 50 s).  Prints the inputs
tried, the rate and the crashes (the first few in full); exit status 1 when there was a crash.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa.testing.fuzz_fap import run  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import record  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None, help="number of inputs (default: until --seconds)")
    ap.add_argument("--seconds", type=float, default=None, help="time budget (default 50 s when --n is not given)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    seconds = args.seconds if args.seconds is not None else (None if args.n else 50.0)
    t0 = time.perf_counter()
    tried, crashes = run(n=args.n, seconds=seconds, seed=args.seed)
    dt = time.perf_counter() - t0
    print(f"fuzz_fap: {tried} inputs in {dt:.1f} s ({tried / dt:.0f}/s, each through both paths), "
          f"seed {args.seed}: {len(crashes)} crashes")
    record("fuzz_fap", ".fap mutations, fast vs reference path: crashes", len(crashes), "", goal="== 0",
           detail=f"{tried:,} inputs in {dt:.0f} s, {tried / dt:.0f}/s, seed {args.seed}")
    for rep in crashes[:3]:
        print("-" * 72)
        print(rep[:4000])
    return 1 if crashes else 0


if __name__ == "__main__":
    sys.exit(main())
