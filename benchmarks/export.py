"""Export speed (issue 6): a 10k-frame decode exported to GLB (exact morph form) and USD (time-sampled
points), in MB/s and as a ratio to writing the same arrays with ``numpy.save`` (goals: GLB ≤ 3×, USD ≤ 10×).

The animation is a 10,000-frame decode of the default model (``mpeg4fa.load_model()``) when this build has
one, else a synthetic 10k-vertex, 120-target animation (``mpeg4fa.testing.animations.large_animation``).
Run: ``python benchmarks/export.py [--frames N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# the 10k-frame decode of the default model (~2.6 GB of points) is this benchmark's workload: above the default
# memory budget of a decode (2 GiB, Limits.memory_budget), so it is raised here unless set
os.environ.setdefault("MPEG4FA_MEMORY_BUDGET", "6G")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import describe  # noqa: E402
from _record import record  # noqa: E402

from mpeg4fa.export import write  # noqa: E402


def make_animation(n_frames: int):
    """The default model (embedded, else authored in code) decoding a 10k-frame stream of every low-level
    FAP; the synthetic animation when neither is available."""
    import mpeg4fa
    from mpeg4fa.fap import FapStream

    try:
        model, what = mpeg4fa.load_model(), "default model"
    except Exception:
        try:
            from mpeg4fa.authoring import build_default_model
            from mpeg4fa.model import FaceModel

            model, what = FaceModel.from_scene(build_default_model()), "default model (authored in code)"
        except Exception as exc:  # no default model in this build
            from mpeg4fa.testing.animations import large_animation

            return large_animation(n_frames=n_frames), f"synthetic 10k vertices (no default model: {exc})"
    s = FapStream.empty(n_frames, fps=25.0)
    t = np.arange(n_frames) / 25.0
    for f in range(3, 69):
        s.set_fap(f, (200 * np.sin(t * (0.7 + f / 30.0))).astype(np.float32))
    return mpeg4fa.decode(model, s), what


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def npsave(path: Path, arrays: list[np.ndarray]) -> None:
    with open(path, "wb") as fh:
        for a in arrays:
            np.save(fh, a)


def glb_arrays(path: Path) -> list[np.ndarray]:
    """The arrays inside a GLB: one per bufferView."""
    import struct

    data = path.read_bytes()
    jlen, = struct.unpack_from("<I", data, 12)
    doc = json.loads(data[20:20 + jlen])
    blob = data[20 + jlen + 8:]
    return [np.frombuffer(blob, np.uint8, bv["byteLength"], bv.get("byteOffset", 0)).copy()
            for bv in doc["bufferViews"]]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=10_000)
    args = ap.parse_args()
    import pygltflib  # noqa: F401  (warm the one-time imports: not export time)
    from pxr import Usd, UsdGeom, UsdMedia, UsdSkel  # noqa: F401

    print(describe())
    t0 = time.perf_counter()
    anim, what = make_animation(args.frames)
    n_vert = sum(m.points.shape[1] for m in anim.meshes)
    print(f"animation: {what}: {anim.n_frames} frames, {len(anim.meshes)} meshes, {n_vert} vertices, "
          f"{sum(len(c.targets) for c in anim.coords)} morph targets (built in {time.perf_counter() - t0:.1f} s)")
    rows = []
    with tempfile.TemporaryDirectory(dir=".") as tmp:
        d = Path(tmp)
        # GLB, exact form.
        t_glb = min(timed(lambda: write(anim, d / "a.glb")) for _ in range(3))
        size = (d / "a.glb").stat().st_size
        arrays = glb_arrays(d / "a.glb")
        t_np = min(timed(lambda: npsave(d / "a.npy", arrays)) for _ in range(3))
        rows.append(("GLB (exact morph form)", size, t_glb, t_np))
        # USD crate, time-sampled local points.
        from mpeg4fa.export._common import local_points

        t_usd = timed(lambda: write(anim, d / "a.usdc"))
        size = (d / "a.usdc").stat().st_size
        pts = [local_points(anim, m).astype(np.float32) for m in range(len(anim.meshes))]
        arrays = pts + [np.asarray(m.faces) for m in anim.meshes]
        t_np = timed(lambda: npsave(d / "b.npy", arrays))
        rows.append(("USD crate (time-sampled points)", size, t_usd, t_np))
        del pts, arrays
    goals = {"GLB (exact morph form)": 3.0, "USD crate (time-sampled points)": 10.0}
    print(f"{'format':34s} {'MB':>9s} {'s':>7s} {'MB/s':>8s} {'np.save s':>10s} {'ratio':>7s} goal")
    for name, size, t, t_np in rows:
        ratio = t / t_np
        print(f"{name:34s} {size / 1e6:9.2f} {t:7.2f} {size / 1e6 / t:8.1f} {t_np:10.3f} {ratio:7.1f} "
              f"≤{goals[name]:.0f}× {'ok' if ratio <= goals[name] else 'MISSED'}")
        record("export", f"{name}, {anim.n_frames:,} frames, {n_vert:,} vertices", ratio, "× numpy.save",
               goal=f"<= {goals[name]:.0f}", detail=f"{size / 1e6:.1f} MB in {t:.2f} s, {size / 1e6 / t:.0f} MB/s; "
               f"numpy.save {t_np:.3f} s", summary=True, fmt=".1f")


if __name__ == "__main__":
    main()
