"""Long hostile-input fuzz run (issue #29): long tokens, amplification and mutations through every reader
(scene + face model + one-frame decode, parse_fap on bytes, iter_fap on an unseekable pipe), under the
fuzz memory budget (mpeg4fa.testing.hostile.FUZZ_BUDGET) with warnings as errors.

A *finding* is a foreign exception (anything but an Mpeg4faError), a warning escaping the library, or an
input taking more than ``--slow`` CPU seconds per MB.  Prints the CPU, the inputs per reader and
generator, the outcome classes (which Mpeg4faError, which limit), the findings and the peak RSS; exit
status 1 on a finding.

The amplification inputs (a finite set, each costly) are taken once per reader first (``--no-sweep``: drawn at
random like the others), then long tokens and mutations.  The figures go to benchmarks/results/fuzz_hostile.json.

Run: ``python benchmarks/fuzz_hostile.py [--n N per reader] [--seconds S] [--seed K]`` (default 50 s).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa.testing import hostile as H  # noqa: E402
from mpeg4fa.limits import Limits  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model, load_average  # noqa: E402
from _record import record  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None, help="inputs per reader (default: until --seconds)")
    ap.add_argument("--seconds", type=float, default=None, help="time budget (default 50 s without --n)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--readers", default=",".join(H.READERS), help="comma-separated: " + ", ".join(H.READERS))
    ap.add_argument("--weights", default="0.2,0.05,0.75",
                    help="generator weights long-token,amplify,mutation (default 0.2,0.05,0.75)")
    ap.add_argument("--slow", type=float, default=2.0, help="CPU seconds per MB of input counted as a stall")
    ap.add_argument("--sweep", action=argparse.BooleanOptionalAction, default=True,
                    help="every amplification input once per reader first, then long tokens and mutations only")
    args = ap.parse_args()
    seconds = args.seconds if args.seconds is not None else (None if args.n else 50.0)
    readers = tuple(r for r in args.readers.split(",") if r)
    weights = tuple(float(w) for w in args.weights.split(","))
    print(f"fuzz_hostile on {cpu_model()}; seed {args.seed}; fuzz budget {H.FUZZ_BUDGET >> 20} MiB "
          f"(default Limits().memory_budget {Limits().memory_budget >> 20} MiB)")
    c0 = time.process_time()
    rep = H.run(n=args.n, seconds=seconds, seed=args.seed, readers=readers, weights=weights, slow_s=args.slow,
                sweep=args.sweep)
    cpu = time.process_time() - c0
    print(rep.text())
    total = sum(rep.inputs.values())
    rate = total / max(rep.seconds, 1e-9)
    print(f"rate {rate:.0f} inputs/s wall, {total / max(cpu, 1e-9):.0f}/s CPU ({cpu:.0f} s CPU); load average "
          f"{load_average()}; peak RSS {rep.peak_rss / 2 ** 20:.0f} MiB = "
          f"{rep.peak_rss / Limits().memory_budget:.1%} of the default budget")
    per = {r: sum(rep.inputs[(r, g)] for g in H.GENERATORS) for r in readers}
    classes = ", ".join(f"{c} {n}" for c, n in rep.classes.most_common(6))
    record("fuzz_hostile", "hostile inputs per reader (fewest)", min(per.values()), "inputs", goal=">= 1000000",
           detail=f"{', '.join(f'{r} {n:,}' for r, n in per.items())}; seed {args.seed}, {rep.seconds:.0f} s",
           summary=True)
    record("fuzz_hostile", "findings (foreign exceptions, escaped warnings, stalls)", rep.n_findings, "", goal="== 0",
           detail=f"outcomes: {classes}", summary=True)
    record("fuzz_hostile", "throughput, all readers", total / max(cpu, 1e-9), "inputs/s of CPU",
           detail=f"{rate:.0f}/s wall at load {load_average()}")
    record("fuzz_hostile", "peak RSS", rep.peak_rss / 2 ** 20, "MiB", goal=f"< {Limits().memory_budget >> 20}",
           detail="the whole process (interpreter, numpy, the readers)")
    return 1 if rep.n_findings else 0


if __name__ == "__main__":
    sys.exit(main())
