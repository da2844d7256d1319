"""Decoder properties (hypothesis), agreement with the plain-loop reference, the exact form, chunks, deform."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mpeg4fa import decode
from mpeg4fa.animate import decode_iter, kernel
from mpeg4fa.animate.reference import ell, reference_decode
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import (D1_POINTS, face_def_mesh, face_def_tables, face_def_transform, face_scene,
                                 feature_points_array, indexed_face_set, shape, synthetic_face, transform)

FP = feature_points_array(D1_POINTS)
HS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
#: the batch backends to test: the compiled kernel when it was built (tests/test_decode_kernel.py says why not)
BACKENDS = ["numpy"] + (["kernel"] if kernel.available() else [])


def _rich_scene(seed: int = 0):
    """Meshes under nested/animated Transforms, low-level, viseme and expression tables, a USE'd mesh."""
    rng = np.random.default_rng(seed)
    skin = indexed_face_set(rng.normal(size=(12, 3)) * 10, [0, 1, 2, 3, -1, 4, 5, 6, -1], def_name="Skin")
    eye = indexed_face_set(rng.normal(size=(6, 3)), [0, 1, 2, -1], def_name="Eye")
    eye_tr = transform([shape(eye)], def_name="EyeL", center=(1, 2, 3), translation=(3, 0, 1),
                       rotation=(0, 1, 0, 0.3), scale=(1, 2, 1), scale_orientation=(1, 0, 0, 0.2))
    head = transform([shape(skin), eye_tr, transform([shape(eye)], translation=(-3, 0, 1))], def_name="Head",
                     center=(0, -10, 0))
    tabs = []
    for f in (3, 4, 5, 19, 31, 48, 50):
        borders = sorted({0, int(rng.integers(-300, -1)), int(rng.integers(1, 300)), int(rng.integers(301, 900))})
        k = int(rng.integers(1, 6))
        idx = rng.choice(12, size=k, replace=False)
        tabs.append(face_def_tables(f, meshes=[face_def_mesh(skin, borders, idx,
                                                              rng.normal(size=(k * (len(borders) - 1), 3)) * 0.01)]))
    tabs.append(face_def_tables(48, transforms=[face_def_transform(head, rotation=(1, 0, 0, 1))]))
    tabs.append(face_def_tables(23, transforms=[face_def_transform(eye_tr, rotation=(0, 1, 0, 1))]))
    tabs.append(face_def_tables(3, transforms=[face_def_transform(eye_tr, field_id=3, translation=(0, -0.1, 0))]))
    tabs.append(face_def_tables(29, transforms=[face_def_transform(eye_tr, field_id=2, scale=(1.1, 1.1, 1))]))
    for v in (1, 2, 10):
        tabs.append(face_def_tables(1, v, meshes=[face_def_mesh(skin, [0, 63], [v], [rng.normal(size=3) * 0.01])]))
    tabs.append(face_def_tables(2, 1, meshes=[face_def_mesh(eye, [0, 30, 63], [0, 1], rng.normal(size=(4, 3)))]))
    return face_scene(FP, tabs, [head])


def _random_stream(rng, t=6, p_mask=0.6):
    s = FapStream(fps=25.0, frame_numbers=np.cumsum(rng.integers(1, 3, size=t)).astype(np.int64),
                  mask=np.zeros((t, 68), bool), values=np.zeros((t, 68), np.float32),
                  viseme=np.zeros((t, 4), np.int16), expression=np.zeros((t, 6), np.int16))
    for f in (3, 4, 5, 19, 23, 29, 31, 48, 50):
        m = rng.random(t) < p_mask
        lo = 0 if f == 3 else -800
        s.values[m, f - 1] = rng.integers(lo, 800, size=int(m.sum()))
        s.mask[m, f - 1] = True
    m = rng.random(t) < p_mask
    s.mask[:, 0] = m
    s.viseme[m] = np.stack([rng.integers(0, 11, m.sum()), rng.integers(0, 11, m.sum()),
                            rng.integers(0, 64, m.sum()), np.zeros(m.sum(), int)], axis=1)
    m = rng.random(t) < p_mask
    s.mask[:, 1] = m
    s.expression[m] = np.stack([rng.integers(0, 2, m.sum()), rng.integers(0, 64, m.sum()),
                                rng.integers(0, 2, m.sum()), rng.integers(0, 64, m.sum()),
                                np.zeros(m.sum(), int), np.zeros(m.sum(), int)], axis=1)
    return s


@HS
@given(seed=st.integers(0, 10_000), unmasked=st.sampled_from(["hold", "zero", "interpolate"]),
       beyond=st.sampled_from(["extrapolate", "clamp"]), tu=st.sampled_from(["fapu", "model"]),
       xu=st.sampled_from(["fapu", "model"]), hl=st.sampled_from(["raw", "unit"]),
       mirror=st.sampled_from([False, True, "lr", "io"]), backend=st.sampled_from(BACKENDS))
def test_agrees_with_reference_decoder(seed, unmasked, beyond, tu, xu, hl, mirror, backend):
    scene = _rich_scene(seed % 7)
    model = FaceModel.from_scene(scene)
    stream = _random_stream(np.random.default_rng(seed))
    opts = dict(unmasked=unmasked, beyond=beyond, table_units=tu, transform_units=xu, highlevel_amplitude=hl,
                mirror=mirror)
    anim = decode(model, stream, range_check="lenient", backend=backend, **opts)
    ref = reference_decode(scene, stream, **opts)
    assert len(ref) == len(anim.meshes) == 3
    for m, r in zip(anim.meshes, ref):
        np.testing.assert_allclose(m.points, r, atol=1e-4, rtol=1e-5)
    assert anim.check_exact(atol=1e-4) <= 1e-4


def test_ell_matches_the_decision_cases():
    # D3's two formulas against the closed form clip(P, lo, hi) − clip(0, lo, hi) used by the fast path
    rng = np.random.default_rng(3)
    for _ in range(2000):
        lo, hi = sorted(rng.integers(-300, 300, size=2).tolist())
        if lo == hi:
            continue
        lo = -math.inf if rng.random() < 0.2 else lo
        hi = math.inf if rng.random() < 0.2 else hi
        p = float(rng.integers(-500, 500))
        assert ell(p, lo, hi) == pytest.approx(float(np.clip(p, lo, hi) - np.clip(0, lo, hi)))


@HS
@given(seed=st.integers(0, 1000), policy=st.sampled_from(["hold", "zero", "interpolate"]),
       beyond=st.sampled_from(["extrapolate", "clamp"]))
def test_all_zero_stream_gives_the_neutral_mesh(seed, policy, beyond):
    scene = _rich_scene(seed % 7)
    model = FaceModel.from_scene(scene)
    s = FapStream.empty(3)
    for f in range(3, 69):
        s.set_fap(f, 0.0, slice(0, 1))
    s.mask[0, :2] = True    # FAP 1/2 transmitted with all-zero fields: no viseme, no expression
    anim = decode(model, s, unmasked=policy, beyond=beyond)
    for m, n in zip(anim.meshes, model.neutral_points()):
        np.testing.assert_allclose(m.points, np.broadcast_to(n, m.points.shape), atol=1e-5)


def _line_model(borders, disp, fap=4):
    ifs = indexed_face_set(np.zeros((3, 3)), [0, 1, 2, -1])
    t = face_def_tables(fap, meshes=[face_def_mesh(ifs, borders, [0], disp)])
    return FaceModel.from_scene(face_scene(FP, [t], [shape(ifs)]))


@st.composite
def _table(draw):
    n = draw(st.integers(2, 6))
    borders = sorted(draw(st.sets(st.integers(-500, 500).filter(bool), min_size=n - 1, max_size=n - 1)) | {0})
    n = len(borders)
    disp = draw(st.lists(st.tuples(*[st.floats(-1, 1)] * 3), min_size=n - 1, max_size=n - 1))
    return borders, disp


@HS
@given(tab=_table(), a=st.floats(0, 1), lam=st.floats(0, 1), j=st.integers(0, 10))
def test_linear_within_one_interval(tab, a, lam, j):
    borders, disp = tab
    m = _line_model(borders, disp)
    j = j % (len(borders) - 1)
    lo, hi = borders[j], borders[j + 1]
    p1, p2 = lo + a * (hi - lo), hi
    pm = lam * p1 + (1 - lam) * p2
    got = [m.deform({4: p})[0][0].astype(np.float64) for p in (p1, p2, pm)]
    np.testing.assert_allclose(got[2], lam * got[0] + (1 - lam) * got[1], atol=1e-5)


@HS
@given(tab=_table(), p=st.integers(-2000, 2000))
def test_clamp_never_leaves_the_outer_borders(tab, p):
    borders, disp = tab
    m = _line_model(borders, disp)
    clamped = m.deform({4: p}, beyond="clamp")[0]
    inside = m.deform({4: float(np.clip(p, borders[0], borders[-1]))})[0]
    np.testing.assert_allclose(clamped, inside, atol=1e-6)


@HS
@given(seed=st.integers(0, 1000), a=st.integers(-800, 800), b=st.integers(-800, 800))
def test_displacements_of_two_faps_add(seed, a, b):
    model = FaceModel.from_scene(_rich_scene(seed % 7))
    n = model.neutral_points()[0]
    da = model.deform({4: a})[0] - n
    db = model.deform({19: b})[0] - n
    dab = model.deform({4: a, 19: b})[0] - n
    np.testing.assert_allclose(dab, da + db, atol=1e-5)


@HS
@given(angle=st.integers(-150_000, 150_000), fap_axis=st.sampled_from([(49, (0, 1, 0)), (48, (1, 0, 0)),
                                                                        (50, (0, 0, 1))]))
def test_rotation_faps_move_known_points_to_known_places(angle, fap_axis):
    fap, axis = fap_axis
    ifs = indexed_face_set([[0, 0, 10], [10, 0, 0], [0, 10, 0]], [0, 1, 2, -1])
    tr = transform([shape(ifs)], center=(0, -10, 0))
    t = face_def_tables(fap, transforms=[face_def_transform(tr, rotation=axis + (1,))])
    m = FaceModel.from_scene(face_scene(FP, [t], [tr]))
    a = angle * 1e-5
    c, s = math.cos(a), math.sin(a)
    p = np.array([[0, 10, 10], [10, 10, 0], [0, 20, 0]], float)   # points relative to the centre (0, −10, 0)
    if axis == (0, 1, 0):
        rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    elif axis == (1, 0, 0):
        rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    else:
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    want = p @ rot.T + (0, -10, 0)
    np.testing.assert_allclose(m.deform({fap: angle})[0], want, atol=1e-4)
    if fap == 49 and angle > 0:
        assert m.deform({fap: angle})[0][0, 0] > 0   # positive yaw turns the nose towards +x (face's left)


def test_chunks_equal_one_batch_and_memory_layout():
    scene = synthetic_face(400, faps=(3, 4, 19, 48), intervals=4, region=0.2, seed=2)
    model = FaceModel.from_scene(scene)
    stream = _random_stream(np.random.default_rng(5), t=37)
    whole = decode(model, stream, range_check="lenient", unmasked="interpolate")
    parts = list(decode_iter(model, stream, chunk=10, range_check="lenient", unmasked="interpolate"))
    assert [p.n_frames for p in parts] == [10, 10, 10, 7]
    assert [p.meta["chunk_start"] for p in parts] == [0, 10, 20, 30]
    np.testing.assert_array_equal(np.concatenate([p.meshes[0].points for p in parts]), whole.meshes[0].points)
    np.testing.assert_array_equal(np.concatenate([p.frame_numbers for p in parts]), whole.frame_numbers)
    pts = whole.meshes[0].points
    assert pts.dtype == np.float32 and pts.shape == (37, 400, 3) and whole.meshes[0].faces.dtype == np.int32
    assert whole.times.dtype == np.float64 and whole.frame_numbers.dtype == np.int64
    # chunks given as an iterable of FapStream pieces decode the same
    pieces = [FapStream(fps=stream.fps, frame_numbers=stream.frame_numbers[a:a + 12], mask=stream.mask[a:a + 12],
                        values=stream.values[a:a + 12], viseme=stream.viseme[a:a + 12],
                        expression=stream.expression[a:a + 12]) for a in range(0, 37, 12)]
    again = decode_iter(model, iter(pieces), chunk=100, range_check="lenient", unmasked="interpolate")
    np.testing.assert_array_equal(next(again).meshes[0].points, whole.meshes[0].points)


def test_deform_matches_decode_and_block_boundaries():
    import mpeg4fa.animate.plan as plan

    scene = synthetic_face(3000, faps=tuple(range(3, 20)), intervals=4, region=0.3, seed=4)
    model = FaceModel.from_scene(scene)
    vals = {f: float(v) for f, v in zip(range(3, 20), np.random.default_rng(1).integers(-400, 400, 17))}
    s = FapStream.empty(1)
    for f, v in vals.items():
        s.set_fap(f, v)
    batch = decode(model, s, range_check="lenient").meshes[0].points[0]
    np.testing.assert_allclose(model.deform(vals)[0], batch, atol=1e-5)
    ref = reference_decode(scene, s)[0][0]
    np.testing.assert_allclose(batch, ref, atol=1e-4)
    segs = plan._plan(model, "extrapolate", "fapu", "fapu").blocks(0)
    assert len(segs) > 1 and segs[0][0] == 0 and segs[-1][1] == 3 * 3000   # several segments, all columns
    assert all(a[1] == b[0] for a, b in zip(segs, segs[1:]))


def test_exact_form_fields():
    scene = _rich_scene(1)
    model = FaceModel.from_scene(scene)
    anim = decode(model, _random_stream(np.random.default_rng(2)), range_check="lenient")
    assert len(anim.coords) == 2 and len(anim.transforms) == 3
    assert [t.parent for t in anim.transforms] == [-1, 0, 0]
    assert [m.transform for m in anim.meshes] == [0, 1, 2]
    assert anim.transforms[0].animated and anim.transforms[1].animated and not anim.transforms[2].animated
    dc = anim.coords[0]
    assert dc.weights.shape == (anim.n_frames, len(dc.targets))
    tg = dc.targets[0]
    assert tg.name.startswith("fap03_open_jaw_m0_i") and tg.deltas.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(anim.transforms[0].rotation, axis=1), 1.0)
    assert anim.feature_points.shape == (84, 3)
    assert anim.check_exact() < 1e-4


@pytest.mark.parametrize("policy", ["hold", "zero"])
def test_streaming_pieces_carry_held_values(policy):
    scene = _rich_scene(3)
    model = FaceModel.from_scene(scene)
    stream = _random_stream(np.random.default_rng(11), t=29, p_mask=0.3)
    whole = decode(model, stream, range_check="lenient", unmasked=policy)

    def pieces():
        for a in range(0, 29, 8):
            r = slice(a, a + 8)
            yield FapStream(fps=stream.fps, frame_numbers=stream.frame_numbers[r], mask=stream.mask[r],
                            values=stream.values[r], viseme=stream.viseme[r], expression=stream.expression[r])

    parts = list(decode_iter(model, pieces(), chunk=3, range_check="lenient", unmasked=policy))
    assert parts[0].meta["n_frames_total"] is None
    for k in range(len(whole.meshes)):
        np.testing.assert_allclose(np.concatenate([p.meshes[k].points for p in parts]), whole.meshes[k].points,
                                   atol=1e-6)
    w_all = sorted(str(w) for w in whole.warnings if w.code == "D11")
    w_parts = sorted(str(w) for p in parts for w in p.warnings if w.code == "D11")
    assert w_all == w_parts


@pytest.mark.parametrize("kw", [dict(unmasked="linear"), dict(beyond="wrap"), dict(table_units="mm"),
                                dict(transform_units="rad"), dict(highlevel_amplitude="full"), dict(mirror="yes"),
                                dict(range_check="off")])
def test_bad_options_are_refused_with_the_decision(kw):
    from mpeg4fa.errors import ValidationError

    model = FaceModel.from_scene(_rich_scene(0))
    with pytest.raises(ValidationError, match=r"\(D\d+\)"):
        decode(model, FapStream.empty(1), **kw)
    with pytest.raises(ValidationError):
        FaceModel.from_scene(_rich_scene(0), displacement_order="random")
    with pytest.raises(ValidationError, match="evaluate"):
        FaceModel.from_scene(_rich_scene(0), fit="evaluate")


def test_deform_refuses_bad_values():
    from mpeg4fa.errors import ValidationError

    model = FaceModel.from_scene(_rich_scene(0))
    for bad in ({3: math.nan}, {69: 1.0}, {"viseme": (15, 0, 0)}, {"expression": (1, 64, 0, 0)}, {1: 3}):
        with pytest.raises(ValidationError):
            model.deform(bad)
