"""Web profile (issue 25): build time, reconstruction error in mm, number of morph targets and GLB size against
the exact FaceDefTables GLB, on the default model.

Streams: the demo's (``mpeg4fa demo``: espeak-ng speech + blinks + a nod; the built-in phoneme timings when
espeak-ng is missing) and a stress stream moving every low-level FAP independently (far more independent
targets than the limit, so the truncated SVD decides the error).  Goal: error ≤ 0.1 mm on the demo at 64
targets.  Run: ``python benchmarks/web.py [--frames N]`` (stress stream length, default 500).
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import mpeg4fa  # noqa: E402
from mpeg4fa.export import gltf  # noqa: E402
from mpeg4fa.web import ERROR_GOAL_MM, web_profile  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model as cpu  # noqa: E402
from _record import record  # noqa: E402


def demo_stream():
    """The demo's stream as ``mpeg4fa demo`` makes it: speech (espeak-ng, else the built-in timings) with the
    default personality's visual prosody (nods, brows, blinks), integer FAP values."""
    from mpeg4fa.cli.demo_cmd import FALLBACK_TIMINGS, TEXT
    from mpeg4fa.errors import MissingDependencyError
    from mpeg4fa.prosody import apply_prosody, from_timings, load_personality, utterance_prosody

    try:
        from mpeg4fa.speech import say

        utt = say(TEXT, fps=25.0)
        st, events, what = utt.stream, utterance_prosody(utt), "espeak-ng"
    except MissingDependencyError:
        from mpeg4fa.speech import lipsync, parse_timings

        timings = parse_timings(FALLBACK_TIMINGS, "<demo>")
        st, events, what = lipsync(timings, fps=25.0), from_timings(timings), "built-in timings"
    apply_prosody(st, events, load_personality(), 0)
    return st.rounded(0), what


def stress_stream(n: int):
    from mpeg4fa.fap.stream import FapStream

    st = FapStream.empty(n, fps=25.0)
    t = np.arange(n) / 25.0
    for f in range(3, 69):
        if f not in (48, 49, 50):
            st.set_fap(f, (150 * np.sin(2 * np.pi * t * (0.3 + 0.05 * f) + f)).astype(np.float32))
    return st


def glb_bytes(anim, **kw) -> int:
    doc, parts = gltf.build(anim, diagnostics=[], meters_per_unit=0.001, **kw)
    acc, views = doc.accessors, doc.bufferViews
    doc.accessors, doc.bufferViews = [], []
    d = gltf.to_dict(doc)
    d["accessors"], d["bufferViews"] = acc, views
    buf = io.BytesIO()
    gltf.write_glb(buf, d, parts)
    return buf.tell()


def row(name: str, anim, k: int, basis: str = "stream", normals: bool = False) -> dict:
    t0 = time.perf_counter()
    prof = web_profile(anim, k, basis=basis, normals=normals)
    built = time.perf_counter() - t0
    size = glb_bytes(anim, coord_targets=prof.targets, normals=normals)
    skin = prof.coords[0]
    return {"stream": name, "limit": k, "basis": basis, "normals": normals, "targets": prof.targets_max,
            "method": skin.method, "seconds": built, "err_max": prof.error_max, "err_rms": skin.error_rms,
            "bytes": size}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=500, help="stress stream frames (default 500)")
    args = ap.parse_args()
    print(f"CPU: {cpu()}; numpy {np.__version__}")
    model = mpeg4fa.load_model(None)
    st, what = demo_stream()
    demo = mpeg4fa.decode(model, st)
    stress = mpeg4fa.decode(model, stress_stream(args.frames))
    rows = []
    for name, anim in ((f"demo ({what}, {demo.n_frames} frames)", demo),
                       (f"every FAP ({stress.n_frames} frames)", stress)):
        exact = glb_bytes(anim)
        print(f"\n{name}: exact-form GLB {exact / 1e6:.2f} MB, "
              f"{sum(len(c.targets) for c in anim.coords[:1])} skin targets before splitting signs")
        print(f"  {'limit':>5} {'basis':>6} {'normals':>7} {'targets':>7} {'method':>8} {'build s':>8} "
              f"{'max mm':>8} {'rms mm':>8} {'GLB MB':>7} {'vs exact':>8}")
        for k, basis, normals in ((64, "stream", False), (64, "stream", True), (32, "stream", False),
                                  (64, "model", False)):
            r = row(name, anim, k, basis, normals)
            rows.append(r)
            print(f"  {k:>5} {basis:>6} {'kept' if normals else 'dropped':>7} {r['targets']:>7} {r['method']:>8} "
                  f"{r['seconds']:>8.3f} {r['err_max']:>8.4f} {r['err_rms']:>8.4f} {r['bytes'] / 1e6:>7.2f} "
                  f"{r['bytes'] / exact:>7.2f}x")
            first = not rows[:-1]
            record("web", f"{name}: limit {k}, {basis} basis, normals {'kept' if normals else 'dropped'}",
                   r["err_max"], "mm max error", goal=f"<= {ERROR_GOAL_MM}" if first else None,
                   detail=f"RMS {r['err_rms']:.4f} mm; {r['targets']} targets ({r['method']}); build "
                   f"{r['seconds']:.2f} s; GLB {r['bytes'] / 1e6:.2f} MB = {r['bytes'] / exact:.2f} × the exact one",
                   group="demo" if anim is demo else "stress", summary=first, fmt=".4f")
    goal = rows[0]["err_max"]
    print(f"\ngoal: demo at 64 targets, error {goal:.4f} mm <= {ERROR_GOAL_MM} mm: "
          f"{'met' if goal <= ERROR_GOAL_MM else 'NOT met'}")


if __name__ == "__main__":
    main()
