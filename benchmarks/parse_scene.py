"""Scene parsing speed: a 19,881-vertex (141²) face with 10 FaceDefTables (target: parse ≤ 0.2 s).

Times are CPU seconds of this process (the code is single-threaded; on a shared machine the wall clock
measures the other jobs).  Prints the best-of-N parse time, its ratio to the 0.2 s target, and ratios to baselines measured in the same
run on the same numbers: numpy.fromstring of all the scene's numbers as one string (the bulk-conversion floor),
numpy.loadtxt of them, and a naive token-by-token Python reader (split + float per token). Also times write().

    python benchmarks/parse_scene.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import io
import platform
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa.scene import parse, write  # noqa: E402
from mpeg4fa.testing.scenes import big_face_text  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import record  # noqa: E402

TARGET_S = 0.2


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return min(times)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    text = big_face_text(side=141, n_tables=10)
    scene = parse(text)
    ifs = scene.find("IndexedFaceSet")[0]
    n_vert = len(ifs["coord"]["point"])
    n_faces = int(np.count_nonzero(ifs["coordIndex"] == -1))
    tables = scene.find("FaceDefTables")
    n_disp = sum(len(m["displacements"]) for t in tables for m in t["faceDefMesh"])
    # the same numbers, as one plain string (what a pure bulk conversion has to read)
    numbers = " ".join(re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?",
                                  text.split("\n", 2)[2].replace(",", " ")))
    n_numbers = numbers.count(" ") + 1
    t_parse = best(lambda: parse(text), args.repeat)
    t_fromstring = best(lambda: np.fromstring(numbers, sep=" "), args.repeat)
    t_loadtxt = best(lambda: np.loadtxt(io.StringIO(numbers.replace(" ", "\n"))), 1)
    t_naive = best(lambda: [float(t) for t in numbers.split()], 1)
    t_write = best(lambda: write(scene), 1)
    print(f"machine: {platform.machine()} {platform.processor() or ''} python {platform.python_version()} "
          f"numpy {np.__version__}")
    print(f"scene: {len(text) / 1e6:.2f} MB, {n_vert} vertices, {n_faces} faces, {len(tables)} FaceDefTables, "
          f"{n_disp} displacement vectors, {n_numbers} numbers")
    print(f"parse:   {t_parse * 1000:8.1f} ms  = {t_parse / TARGET_S:.2f} x target ({TARGET_S * 1000:.0f} ms)"
          f"  {'OK' if t_parse <= TARGET_S else 'SLOWER THAN TARGET'}")
    print(f"  vs numpy.fromstring of the same numbers {t_fromstring * 1000:8.1f} ms: {t_parse / t_fromstring:.2f} x")
    print(f"  vs numpy.loadtxt of the same numbers    {t_loadtxt * 1000:8.1f} ms: {t_parse / t_loadtxt:.3f} x")
    print(f"  vs naive split + float() per token      {t_naive * 1000:8.1f} ms: {t_parse / t_naive:.2f} x")
    print(f"write:   {t_write * 1000:8.1f} ms")
    record("parse_scene", f"parse a {n_vert:,}-vertex face with {len(tables)} FaceDefTables ({len(text) / 1e6:.1f} MB)",
           t_parse * 1000, "ms CPU", goal=f"<= {TARGET_S * 1000:.0f}",
           detail=f"{t_parse / t_fromstring:.2f}× numpy.fromstring of the same numbers", summary=True)
    record("parse_scene", "parse / numpy.loadtxt of the same numbers", t_parse / t_loadtxt, "×")
    record("parse_scene", "parse / naive split + float() per token", t_parse / t_naive, "×")
    record("parse_scene", "write the same scene (one repr per float)", t_write * 1000, "ms CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
