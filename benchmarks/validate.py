"""Validation speed: `validate` on a ~10k-vertex model with tables for every FAP, viseme and expression
(the default model decimated with `simplify`), goal < 2 s including parsing, in CPU seconds of this process
(the machine may be shared); and (issue 20) the one-shot ``mpeg4fa validate models/default_face.wrl.gz`` in a
fresh process (start-up included) on the default model (20,711 vertices), goal < 2 s.  Prints the times, the
share of each stage, the CPU and the ratios to the goals."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))   # benchmarks/_machine.py, _record.py
from _machine import describe  # noqa: E402
from _record import record  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--vertices", type=int, default=10_000, help="total vertices of the model to validate")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from mpeg4fa.authoring import simplify_scene
    from mpeg4fa.model import FaceModel, default_model_path
    from mpeg4fa.scene import load, save
    from mpeg4fa.validate import validate

    full = load(default_model_path())
    sizes = [len(c.neutral) for c in FaceModel.from_scene(full).coords]
    total, skin = sum(sizes), max(sizes)
    target = max(1000, skin - (total - args.vertices))
    scene = simplify_scene(full, target)
    model = FaceModel.from_scene(scene)
    n = sum(len(c.neutral) for c in model.coords)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "face10k.wrl.gz"
        save(scene, path)
        times = []
        for _ in range(args.repeat):
            t = time.process_time()
            findings = validate(path)
            times.append(time.process_time() - t)
        t = time.process_time()
        load(path)
        parse = time.process_time() - t
    best = min(times)
    errors = sum(f.severity == "error" for f in findings)
    warnings = sum(f.severity == "warning" for f in findings)
    print(f"model: {n} vertices in {len(model.coords)} coordinates, {len(model.tables)} FaceDefTables")
    print(f"validate: best {best:.3f} s of {args.repeat} (parse {parse:.3f} s of it); "
          f"{errors} errors, {warnings} warnings")
    print(f"ratio to the 2 s goal: {best / 2.0:.2f} ({'met' if best < 2.0 else 'NOT met'})")
    record("validate", f"validate a {n:,}-vertex model with {len(model.tables)} FaceDefTables", best, "s CPU",
           goal="< 2", detail=f"parse {parse:.2f} s of it; best of {args.repeat}", summary=True)
    cli = Path(sys.executable).with_name("mpeg4fa")
    walls, cpus = [], []
    for _ in range(args.repeat):
        r0 = os.times()
        t = time.perf_counter()
        subprocess.run([str(cli), "validate", str(default_model_path())], capture_output=True, check=False)
        walls.append(time.perf_counter() - t)
        r1 = os.times()
        cpus.append((r1.children_user - r0.children_user) + (r1.children_system - r0.children_system))
    w = min(walls)
    print(f"GOAL one-shot `mpeg4fa validate` of the default model (start-up included) < 2 s: best {w:.2f} s wall, "
          f"{min(cpus):.2f} s CPU of {args.repeat} ({'met' if w < 2.0 else 'NOT met'})")
    record("validate", "one-shot `mpeg4fa validate` of the default model (start-up included)", w, "s wall",
           goal="< 2", detail=f"{min(cpus):.2f} s CPU; best of {args.repeat}")
    print(describe())


if __name__ == "__main__":
    main()
