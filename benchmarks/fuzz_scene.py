"""Long fuzz run of the scene reader: mutated seed scenes + random token soups.

Reports inputs tried, how many parsed, and crashes (any exception that is not an Mpeg4faError, or a written
scene that does not read back equal).  Goal: 0 crashes.

    python benchmarks/fuzz_scene.py --n 200000 --seconds 50 --seed 1
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa.errors import Mpeg4faError  # noqa: E402
from mpeg4fa.scene import parse  # noqa: E402
from mpeg4fa.testing.fuzz_scene import FUZZ_LIMITS, TOKENS, fuzz_once, mutate, seeds  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import record  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="maximum number of inputs")
    ap.add_argument("--seconds", type=float, default=30.0, help="time budget")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--show", type=int, default=5, help="crashing inputs to print")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    SEEDS = seeds()
    crashes: list[tuple[str, BaseException]] = []
    tried = parsed = 0
    t0 = time.perf_counter()
    while tried < args.n and time.perf_counter() - t0 < args.seconds:
        r = rng.random()
        if r < 0.8:
            text = mutate(rng.choice(SEEDS), rng)
        elif r < 0.9:
            text = mutate(rng.choice(SEEDS), rng, n_edits=rng.randint(5, 30))
        else:
            text = "#VRML V2.0 utf8\n" + " ".join(rng.choice(TOKENS) for _ in range(rng.randint(1, 60)))
        tried += 1
        exc = fuzz_once(text)
        if exc is not None:
            crashes.append((text, exc))
            continue
        try:
            parse(text, limits=FUZZ_LIMITS)
            parsed += 1
        except Mpeg4faError:
            pass
    dt = time.perf_counter() - t0
    print(f"fuzz_scene: {tried} inputs in {dt:.1f} s ({tried / dt:.0f}/s), {parsed} parsed, "
          f"{len(crashes)} crashes (non-Mpeg4faError exceptions or failed round trips)")
    record("fuzz_scene", "scene mutations and token soups: crashes", len(crashes), "", goal="== 0",
           detail=f"{tried:,} inputs in {dt:.0f} s, {tried / dt:.0f}/s, {parsed:,} parsed, seed {args.seed}")
    for text, exc in crashes[:args.show]:
        print(f"--- {type(exc).__name__}: {exc}\n{text[:500]!r}")
    return 1 if crashes else 0


if __name__ == "__main__":
    sys.exit(main())
