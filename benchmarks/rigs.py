"""FAP -> ARKit -> FAP round trip on the default model (issue 24): feature-point error in mm.

For each stream (a lipsync stream made from ../shared/realdata/speech/hello_welcome.json and the real Xface
streams in ../shared/realdata/xface), keep the FAPs the ARKit mapping covers, convert to the 52 ARKit weights
(bounded least squares), back to FAPs, decode both on the default model and compare the skin vertices
nearest to the MPEG-4 feature points, frame by frame.  Prints the CPU, mean / 95th percentile / max error in mm
and the conversion speed.  Run: ``.venv/bin/python benchmarks/rigs.py`` (about 20 s).
"""

from __future__ import annotations

import subprocess
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import mpeg4fa
from mpeg4fa.fap import read_fap
from mpeg4fa.rigs import curves_to_stream, effective_faps, load_rig, stream_to_curves
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model as cpu  # noqa: E402
from _record import record  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "realdata"


def covered_only(stream, rig):
    """The stream with its effective FAP values (D6 hold) on the FAPs the mapping covers, others 0."""
    from mpeg4fa.fap.stream import FapStream

    f = effective_faps(stream)
    out = FapStream.empty(stream.n_frames, fps=stream.fps)
    out.frame_numbers = stream.frame_numbers.copy()
    cov = rig.covered.copy()
    for a in rig.angles:
        if a.fap:
            cov[a.fap - 1] = True
    out.values[:, cov] = f[:, cov]
    out.mask[:, cov] = True
    return out


def fp_vertices(model):
    """(mesh, vertex) of the vertex nearest to each present feature point (neutral face), and the points'
    MPEG-4 groups (2 jaw/inner lips, 3 eyes, 4 brows, 5 cheeks, 6 tongue, 8 outer lips, 9 nose, ...)."""
    from mpeg4fa import spec

    pts = model.neutral_points()
    fp = model.feature_points[model.fp_present]
    groups = np.array([p.group for p in spec.feature_points()])[model.fp_present]
    out = []
    for p in fp:
        best = min(((m, int(np.argmin(np.linalg.norm(v - p, axis=1)))) for m, v in enumerate(pts)),
                   key=lambda mv: np.linalg.norm(pts[mv[0]][mv[1]] - p))
        out.append(best)
    return out, groups


def fp_track(anim, verts) -> np.ndarray:
    return np.stack([anim.meshes[m].points[:, v] for m, v in verts], axis=1)   # (T, P, 3)


def main() -> int:
    print(f"CPU: {cpu()}")
    model = mpeg4fa.load_model(None)
    rig = load_rig("arkit")
    verts, groups = fp_vertices(model)
    streams = []
    with tempfile.TemporaryDirectory() as tmp:
        speech = REAL / "speech" / "hello_welcome.json"
        if speech.is_file():
            out = Path(tmp) / "lipsync.fap"
            subprocess.run([str(Path(sys.executable).with_name("mpeg4fa")), "lipsync", str(speech), "-o", str(out)],
                           check=True, capture_output=True)
            streams.append(("lipsync hello_welcome", read_fap(out)))
        for name in ("anger", "joy", "hate"):
            p = REAL / "xface" / f"{name}.fap"
            if p.is_file():
                streams.append((f"xface {name}", read_fap(p, lenient=True)))
    print(f"{'stream':24} {'frames':>6} {'mean mm':>8} {'p95 mm':>7} {'max mm':>7} {'to ms/f':>7} {'from ms/f':>9}  "
          "max mm by feature-point group (2 jaw+inner lips, 3 eyes, 4 brows, 5 cheeks, 6 tongue, 8 outer lips, "
          "9 nose)")
    if streams:                                   # warm up (scipy.optimize import, table reads)
        curves_to_stream(stream_to_curves(covered_only(streams[0][1], rig), rig), rig)
    for label, st in streams:
        ref = covered_only(st, rig)
        t0 = time.perf_counter()
        curves = stream_to_curves(ref, rig)
        t1 = time.perf_counter()
        back = curves_to_stream(curves, rig, fps=ref.fps)
        dt = (t1 - t0, time.perf_counter() - t1)
        back.frame_numbers = ref.frame_numbers.copy()
        a = fp_track(mpeg4fa.decode(model, ref, exact=False), verts)
        b = fp_track(mpeg4fa.decode(model, back, exact=False), verts)
        e2 = np.linalg.norm(a - b, axis=2)                  # (T, P)
        err = e2.ravel()
        by = "  ".join(f"{g}:{e2[:, groups == g].max():.2f}" for g in (2, 3, 4, 5, 6, 8, 9) if (groups == g).any())
        print(f"{label:24} {st.n_frames:6d} {err.mean():8.3f} {np.percentile(err, 95):7.3f} {err.max():7.3f} "
              f"{1000 * dt[0] / st.n_frames:7.2f} {1000 * dt[1] / st.n_frames:9.3f}  {by}")
        record("rigs", f"FAP -> ARKit -> FAP round trip, {label} ({st.n_frames} frames): mean error", float(err.mean()),
               "mm", detail=f"p95 {np.percentile(err, 95):.3f} mm, max {err.max():.3f} mm; max by region "
               f"{by.replace(':', ': ').replace('  ', ', ')}; FAP→ARKit {1000 * dt[0] / st.n_frames:.2f} ms/frame, "
               f"ARKit→FAP {1000 * dt[1] / st.n_frames:.3f} ms/frame", group="roundtrip", fmt=".3f")
    # a one-minute iPhone capture (60 fps, random weights on 10 shapes at a time, head moving): ARKit -> FAP
    from mpeg4fa.rigs import Curves

    rng = np.random.default_rng(1)
    t_n = 3600
    w = np.zeros((t_n, 52))
    for k in range(t_n):
        pick = rng.choice(52, 10, replace=False)
        w[k, pick] = rng.uniform(0, 1, 10)
    ang = np.zeros((t_n, 9))
    ang[:, :3] = rng.uniform(-0.3, 0.3, (t_n, 3))
    cap = Curves(np.arange(t_n) / 60.0, w, list(rig.shapes), np.ones(52, bool), ang,
                 [a.name for a in rig.angles], np.ones(9, bool))
    t0 = time.perf_counter()
    curves_to_stream(cap, rig, fps=25)
    dt = time.perf_counter() - t0
    print(f"ARKit capture -> FAP: {t_n} frames (1 min at 60 fps) in {dt:.2f} s ({1000 * dt / t_n:.2f} ms/frame, "
          f"{t_n / 60 / dt:.0f}x real time)")
    record("rigs", f"ARKit capture -> FAP, {t_n} frames (1 min at 60 fps, 10 shapes active, head moving)", t_n / 60 / dt,
           "× real time", detail=f"{dt:.2f} s, {1000 * dt / t_n:.2f} ms/frame", group="import")
    return 0


if __name__ == "__main__":
    sys.exit(main())
