"""Differential property test: random small face models and streams, decoded by mpeg4fa and by the suite's
independent reference (conformance/reference.py), must agree (D2–D7, D9).  The expected values are the
reference's, which follows the DECISIONS text with plain loops; mpeg4fa's output is the thing under test."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conformance import reference as ref
from conformance.build import one_face, stream
from conformance.emit import fap_bytes, scene_text
from conformance.model import Mesh, MeshEntry, Shape, Table, Xf, XfEntry
from mpeg4fa import conformance as conform

small = st.floats(-2, 2, allow_nan=False).map(lambda x: round(x, 3))
vec3 = st.tuples(small, small, small)
axis = st.sampled_from([(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0.6, 0, 0.8)])
LOW_FAPS = [3, 4, 6, 7, 19, 27, 31, 48, 51, 53, 63]


@st.composite
def borders(draw):
    neg = sorted(set(draw(st.lists(st.integers(-600, -1), max_size=3))))
    pos = sorted(set(draw(st.lists(st.integers(1, 600), max_size=3))))
    b = neg + [0] + pos
    if len(b) < 2:
        b = [0, draw(st.integers(1, 600))]
    return b


@st.composite
def cases(draw):
    n_pts = draw(st.integers(3, 6))
    mesh = Mesh("M", [draw(vec3) for _ in range(n_pts)], [list(range(n_pts))])
    tables = []
    for fap in draw(st.lists(st.sampled_from(LOW_FAPS), min_size=1, max_size=3)):
        b = draw(borders())
        idx = draw(st.lists(st.integers(0, n_pts - 1), min_size=1, max_size=n_pts, unique=True))
        disp = [tuple(c * 0.01 for c in draw(vec3)) for _ in range(len(idx) * (len(b) - 1))]
        tables.append(Table(fap, meshes=[MeshEntry(mesh, b, idx, disp)]))
    inner = Xf("Inner", [Shape(mesh)], translation=draw(vec3), rotation=(*draw(axis), draw(small)),
               scale=tuple(1 + abs(c) / 4 for c in draw(vec3)), center=draw(vec3),
               scale_orientation=(*draw(axis), draw(small)))
    outer = Xf("Outer", [inner], translation=draw(vec3), rotation=(*draw(axis), draw(small)))
    for fap in draw(st.lists(st.sampled_from([48, 49, 3, 29]), max_size=2, unique=True)):
        fid = draw(st.sampled_from([1, 2, 3]))
        target = draw(st.sampled_from([inner, outer]))
        tables.append(Table(fap, xforms=[XfEntry(target, fid, rotation_def=(*draw(axis), 0.5),
                                                 scale_def=(1.01, 0.99, 1.0), translation_def=draw(vec3))]))
    for fap, sel in draw(st.lists(st.sampled_from([(1, 1), (1, 2), (2, 1), (2, 3)]), max_size=3, unique=True)):
        b = [0, draw(st.integers(1, 63))]
        tables.append(Table(fap, sel, meshes=[MeshEntry(mesh, b, [draw(st.integers(0, n_pts - 1))],
                                                        [tuple(c * 0.01 for c in draw(vec3))])]))
    faps = sorted({t.fap for t in tables if t.fap >= 3})
    recs = []
    frame = 0
    for _ in range(draw(st.integers(1, 4))):
        frame += draw(st.integers(1, 3))
        low = {f: draw(st.integers(-800, 800)) for f in faps if draw(st.booleans())}
        low = {f: (abs(v) if f == 3 else v * (100 if f in (48, 49) else 1)) for f, v in low.items()}
        vis = (draw(st.integers(0, 3)), draw(st.integers(0, 3)), draw(st.integers(0, 63)), 0) \
            if draw(st.booleans()) else None
        expr = (draw(st.integers(0, 3)), draw(st.integers(0, 63)), draw(st.integers(0, 3)), draw(st.integers(0, 63)),
                draw(st.integers(0, 1)), 0) if draw(st.booleans()) else None
        recs.append((frame, low, vis, expr))
    options = {"beyond": draw(st.sampled_from(["extrapolate", "clamp"])),
               "unmasked": draw(st.sampled_from(["hold", "zero", "interpolate"])),
               "displacement_order": draw(st.sampled_from(["vertex", "interval"])),
               "table_units": draw(st.sampled_from(["fapu", "model"])),
               "mirror": draw(st.sampled_from([False, True, "lr", "io"])),
               "highlevel_amplitude": draw(st.sampled_from(["raw", "unit"]))}
    return one_face(tables, [outer]), stream(25, recs), options


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_mpeg4fa_agrees_with_reference(case):
    scene, fs, options = case
    want = ref.decode(scene, fs, options)
    with tempfile.TemporaryDirectory() as tmp:
        sp, fp_ = Path(tmp) / "scene.wrl", Path(tmp) / "stream.fap"
        sp.write_text(scene_text(scene), encoding="utf-8")
        fp_.write_bytes(fap_bytes(fs))
        got = conform.decode_in_process(sp, fp_, options)
    scale = max(1.0, float(np.abs(want["points_000"]).max()))
    ok, worst, msg = conform.compare(want, got, 2e-5 * scale)
    assert ok, msg
