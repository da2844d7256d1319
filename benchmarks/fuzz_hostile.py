"""Long hostile-input fuzz run (issue #29): long tokens, amplification and mutations through every reader
(scene + face model + one-frame decode, parse_fap on bytes, iter_fap on an unseekable pipe), under the
fuzz memory budget (mpeg4fa.testing.hostile.FUZZ_BUDGET) with warnings as errors.

A *finding* is a foreign exception (anything but an Mpeg4faError), a warning escaping the library, or an
input taking more than ``--slow`` CPU seconds per MB.  Prints the CPU, the inputs per reader and
generator, the outcome classes (which Mpeg4faError, which limit), the findings and the peak RSS; exit
status 1 on a finding.

Run: ``python benchmarks/fuzz_hostile.py [--n N per reader] [--seconds S] [--seed K]`` (default 50 s).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa.testing import hostile as H  # noqa: E402
from mpeg4fa.limits import Limits  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None, help="inputs per reader (default: until --seconds)")
    ap.add_argument("--seconds", type=float, default=None, help="time budget (default 50 s without --n)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--readers", default=",".join(H.READERS), help="comma-separated: " + ", ".join(H.READERS))
    ap.add_argument("--weights", default="0.2,0.05,0.75",
                    help="generator weights long-token,amplify,mutation (default 0.2,0.05,0.75)")
    ap.add_argument("--slow", type=float, default=2.0, help="CPU seconds per MB of input counted as a stall")
    args = ap.parse_args()
    seconds = args.seconds if args.seconds is not None else (None if args.n else 50.0)
    readers = tuple(r for r in args.readers.split(",") if r)
    weights = tuple(float(w) for w in args.weights.split(","))
    print(f"fuzz_hostile on {cpu_model()}; seed {args.seed}; fuzz budget {H.FUZZ_BUDGET >> 20} MiB "
          f"(default Limits().memory_budget {Limits().memory_budget >> 20} MiB)")
    rep = H.run(n=args.n, seconds=seconds, seed=args.seed, readers=readers, weights=weights, slow_s=args.slow)
    print(rep.text())
    rate = sum(rep.inputs.values()) / max(rep.seconds, 1e-9)
    print(f"rate {rate:.0f} inputs/s; peak RSS {rep.peak_rss / 2 ** 20:.0f} MiB = "
          f"{rep.peak_rss / Limits().memory_budget:.1%} of the default budget")
    return 1 if rep.n_findings else 0


if __name__ == "__main__":
    sys.exit(main())
