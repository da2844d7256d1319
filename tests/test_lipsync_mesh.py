"""Lip closure measured on decoded meshes: the inner-lip gap between the vertices at FP 2.2 and FP 2.3 (y
distance) must drop below 20 MNS counts (2 % of MNS0, in model units) inside every /p b m/.

Two models: one built here whose tables move the lips exactly as the FAP definitions say (FAP 4 lowers
FP 2.2 by P4 × MNS, FAP 5 raises 2.3 by P5 × MNS, and FAP 3 lowers 2.3 by g × P3 × MNS: g = 0 is the MPEG-4
open_jaw, g = 1 a lower lip riding on the jaw; D3 with D = ±1 per unit), and the embedded default model
once the build ships it.
"""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa.errors import ValidationError
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import (D1_POINTS, face_def_mesh, face_def_tables, face_scene, feature_points_array,
                                 indexed_face_set, shape)
from mpeg4fa.quality import calibrate_jaw_gain, closure_calibration, lip_vertices, mesh_quality
from mpeg4fa.speech import Timings, lipsync, read_timings

MNS = 30 / 1024          # D1 worked example: MNS0 = 30
BOUND = 20 * MNS


def lips_model(jaw_factor: float = 0.0, slit: float = 0.0, joy_drop: float = 0.0,
               push_from: int | None = None) -> FaceModel:
    """Four lip vertices: 0 upper inner mid (at FP 2.2), 1 lower inner mid (same place: lips touch), 2/3
    corners.  Tables in FAPU units (D3): displacement per FAP unit, times MNS.  ``push_from``: FAP 5 beyond
    that many units raises the lower lip at half the rate and pushes the upper lip up with it (as the default
    model's lower-lip FAPs do, ``press_from``): the inner-lip gap stops closing there."""
    p22 = np.array(D1_POINTS["2.2"], float)
    pts = np.array([p22, p22 - (0, slit, 0), p22 + (25, -1, -3), p22 + (-25, -1, -3)])
    ifs = indexed_face_set(pts, [0, 2, 1, -1, 0, 1, 3, -1], def_name="Lips")
    if push_from is None:
        fap5 = face_def_mesh(ifs, [-4000, 0, 4000], [1], [(0, 1, 0), (0, 1, 0)])
    else:   # vertex-major (MPEG4-FBA.md §4.3): upper lip's three intervals, then the lower lip's
        fap5 = face_def_mesh(ifs, [-4000, 0, push_from, 4000], [0, 1],
                             [(0, 0, 0), (0, 0, 0), (0, 0.5, 0), (0, 1, 0), (0, 1, 0), (0, 0.5, 0)])
    tables = [
        face_def_tables(3, meshes=[face_def_mesh(ifs, [0, 5000], [1, 2], [(0, -jaw_factor, 0), (0, -0.5, 0)])]),
        face_def_tables(4, meshes=[face_def_mesh(ifs, [-2000, 0, 2000], [0], [(0, -1, 0), (0, -1, 0)])]),
        face_def_tables(5, meshes=[fap5]),
        face_def_tables(17, meshes=[face_def_mesh(ifs, [-2000, 0, 2000], [0], [(0, 0, 1), (0, 0, 1)])]),
    ]
    if joy_drop:   # expression 1 (joy) lowers the lower lip by joy_drop model units at intensity 63 (D5)
        tables.append(face_def_tables(2, select=1, meshes=[face_def_mesh(ifs, [0, 63], [1], [(0, -joy_drop / 63, 0)])]))
    fp = feature_points_array(D1_POINTS | {"2.3": tuple(p22)})
    return FaceModel.from_scene(face_scene(fp, tables, [shape(ifs)]))


def generated() -> Timings:
    labels = "_ m A: p u: b i: m @ p l V m z _".split()
    durs = [0.2, 0.07, 0.2, 0.02, 0.15, 0.05, 0.12, 0.09, 0.06, 0.03, 0.07, 0.15, 0.1, 0.12, 0.3]
    t = np.concatenate([[0], np.cumsum(durs)])
    return Timings(labels, t[:-1], t[1:], alphabet="espeak")


def test_lip_vertices_are_told_apart_by_their_faps():
    m = lips_model()
    assert lip_vertices(m) == {"upper": (0, 0), "lower": (0, 1)}
    assert calibrate_jaw_gain(m) == pytest.approx(0.0)
    assert calibrate_jaw_gain(lips_model(0.8)) == pytest.approx(0.8)
    assert calibrate_jaw_gain(lips_model(1.0)) == pytest.approx(1.0)


def test_mesh_closure_on_generated_and_fixture_timings(realdata):
    m = lips_model()
    cases = [generated()] + [read_timings(p) for p in sorted((realdata / "speech").glob("*.json"))]
    for t in cases:
        s = lipsync(t, fps=25)
        q = mesh_quality(m, s, t)
        assert q["count"] > 0 and q["share"] == 1.0, q["failures"]
        assert q["bound_model_units"] == pytest.approx(BOUND)
        assert q["max_open_gap"] > 100 * MNS      # the mouth does open between closures


def test_open_gap_scales_with_fapu_terms():
    # gap on the mesh (model units) = MNS × (−P4 − P5) for this model: compare frame by frame
    from mpeg4fa import decode
    from mpeg4fa.quality import mesh_lip_gap

    m = lips_model()
    t = generated()
    s = lipsync(t, fps=25)
    gap = mesh_lip_gap(decode(m, s, exact=False), lip_vertices(m))
    v = s.values.astype(np.float64)
    assert np.allclose(gap, MNS * (-v[:, 3] - v[:, 4]), atol=1e-4)


@pytest.mark.parametrize("jaw_factor", [1.0, 0.6, 1.5])
def test_calibration_handles_a_lower_lip_carried_by_the_jaw(jaw_factor):
    # a model whose jaw table also lowers the lower lip: the standard-convention stream (FAP 5 = −FAP 4 +
    # press in a closure) leaves the lips open by about jaw_factor × P3; the calibrated stream closes them
    m = lips_model(jaw_factor)
    t = generated()
    plain = mesh_quality(m, lipsync(t, fps=25), t)
    cal = closure_calibration(m)
    assert cal["jaw_gain"] == pytest.approx(jaw_factor)
    fixed = mesh_quality(m, lipsync(t, fps=25, jaw_gain=cal["jaw_gain"], press=cal["press"]), t)
    assert plain["share"] < 1.0 and fixed["share"] == 1.0


def test_calibration_closes_a_model_whose_neutral_lips_are_apart():
    m = lips_model(slit=1.0)      # neutral lower lip 1 model unit (34 MNS counts) below the upper: a slit
    t = generated()
    before = mesh_quality(m, lipsync(t, fps=25), t)
    cal = closure_calibration(m)
    assert cal["neutral_gap"] == pytest.approx(1.0) and cal["jaw_gain"] == pytest.approx(0.0)
    after = mesh_quality(m, lipsync(t, fps=25, jaw_gain=cal["jaw_gain"], press=cal["press"]), t)
    assert before["share"] < 1.0 and after["share"] == 1.0


def with_marks(t: Timings) -> Timings:
    from mpeg4fa.speech.timings import Bookmark

    t.bookmarks = [Bookmark(0.25, "emo::-)"), Bookmark(0.9, "emo:surprise"), Bookmark(1.3, "emo::-(")]
    return t


def test_calibration_cancels_expressions_that_open_the_lips():
    m = lips_model(joy_drop=3.0)
    t = with_marks(generated())
    cal = closure_calibration(m)
    levels, gaps = cal["expression_gap"][1]
    assert np.allclose(gaps, np.array(levels) * 3.0 / 63)          # D5: P = intensity, D = drop / 63
    plain = mesh_quality(m, lipsync(t, fps=25), t)
    fixed = mesh_quality(m, lipsync(t, fps=25, calibration=cal), t)
    assert plain["share"] < 1.0 and fixed["share"] == 1.0
    s = lipsync(t, fps=25, calibration=cal)
    assert s.expression[:, 1].max() == 50                          # the expression itself is kept


def _default_model():
    from mpeg4fa.model import load_model

    return load_model(None)


def test_default_model_closes_every_bilabial(realdata):
    model = _default_model()
    cal = closure_calibration(model)
    cases = [generated()] + [read_timings(p) for p in sorted((realdata / "speech").glob("*.json"))]
    for t in cases + [with_marks(generated())]:
        s = lipsync(t, fps=25, calibration=cal)
        q = mesh_quality(model, s, t)
        assert q["share"] == 1.0, q["failures"]
        assert q["max_open_gap"] > 100 * float(model.fapu["MNS0"]) / 1024   # and the mouth does open


def test_expression_dips_where_compensation_would_distort():
    # joy opens these lips by 20 model units at 63: more than 150 FAP 5 units (4.4 model units) can cancel,
    # so the intensity dips inside the closures — and only there
    m = lips_model(joy_drop=20.0)
    t = with_marks(generated())
    cal = closure_calibration(m)
    s = lipsync(t, fps=25, calibration=cal)
    assert mesh_quality(m, s, t)["share"] == 1.0
    fr_m = int(np.argmin(np.abs(s.times - (t.start[7] + t.end[7]) / 2)))     # /m/ 0.79–0.88 s
    assert t.labels[7] == "m" and s.expression[fr_m, 0] == 1 and s.expression[fr_m, 1] < 20
    fr_i = int(np.argmin(np.abs(s.times - (t.start[4] + t.end[4]) / 2)))     # /u:/, no closure near: joy 50
    assert s.expression[fr_i, 1] == 50
    assert (s.values[:, 4] <= 3720).all()


def test_calibration_measures_gap_closing_when_the_lower_lip_pushes():
    # FAP 5 beyond C = 40 units raises FP 2.3 at half the rate and pushes 2.2 up just as far: the lower lip
    # keeps rising (MNS·(C + (P − C)/2)) but the gap closes by MNS·min(P, C) only — the response must say so
    C = 40
    m = lips_model(push_from=C, joy_drop=3.0)
    assert lip_vertices(m) == {"upper": (0, 0), "lower": (0, 1)}        # told apart at a small probe (20)
    cal = closure_calibration(m)
    lv, closing = (np.asarray(x, float) for x in cal["fap5_response"])
    assert lv[0] == 0 and lv.max() >= 1860 and (np.diff(closing) >= 0).all()
    np.testing.assert_allclose(closing, MNS * np.minimum(lv, C), atol=1e-4)
    assert cal["fap5_per_unit"] == pytest.approx(MNS, rel=1e-4)
    assert cal["jaw_gain"] == pytest.approx(0.0) and cal["neutral_gap"] == pytest.approx(0.0)
    # lipsync: joy lowers the lower lip by 3 × 50/63 = 2.4 model units (81 MNS) at intensity 50, more than
    # FAP 5 closes beyond the closure's own press (< C − 6 = 34 MNS); on the model without the push the same
    # expression is cancelled by FAP 5 alone (150 units > 81), so only here must the intensity dip
    t = with_marks(generated())
    s = lipsync(t, fps=25, calibration=cal)
    assert mesh_quality(m, s, t)["share"] == 1.0
    lin = lipsync(t, fps=25, calibration=closure_calibration(lips_model(joy_drop=3.0)))
    fr_m = int(np.argmin(np.abs(s.times - (t.start[7] + t.end[7]) / 2)))     # /m/ 0.79–0.88 s, joy at 50
    assert t.labels[7] == "m" and lin.expression[fr_m, 1] == 50 and s.expression[fr_m, 1] < 50
    # and the compensation stops where FAP 5 stops closing: no FAP 5 beyond C that only pushes both lips
    plain = lipsync(generated(), fps=25, calibration=cal)
    assert plain.values[fr_m, 4] < C and s.values[fr_m, 4] <= C + 1e-3
    fr_i = int(np.argmin(np.abs(s.times - (t.start[4] + t.end[4]) / 2)))     # /u:/, no closure near
    assert s.expression[fr_i, 1] == 50


def test_closure_hands_to_the_upper_lip_what_the_pushing_lower_lip_cannot_close():
    # FAP 5 closes the gap by at most 12 units here (it pushes the upper lip beyond): a closure after an open
    # vowel (FAP 4 < 0, the upper lip raised) asks more of it, so the calibrated stream lowers the upper lip
    # (FAP 4, linear in this model) by the excess and keeps FAP 5 at or below its plateau (12).  Gap on this
    # mesh (model units) = −MNS × (P4 + min(P5, 12)) for P5 ≥ 0; a full closure asks P4 + P5 = press.
    from mpeg4fa import decode
    from mpeg4fa.quality import mesh_lip_gap
    from mpeg4fa.quality.lipsync import plateau_start
    from mpeg4fa.speech.coarticulation import CLOSURE_BILABIAL, Coarticulator, prepare
    from mpeg4fa.speech.phonemes import load_phoneme_set

    m = lips_model(push_from=12)
    t = generated()
    cal = closure_calibration(m)
    assert plateau_start(cal["fap5_response"]) == 12.0 and plateau_start(cal["fap4_response"]) == np.inf
    pset = load_phoneme_set("en")
    eng = Coarticulator(prepare(t, pset), pset, fps=25.0, n_frames=len(lipsync(t, fps=25).times),
                        jaw_gain=cal["jaw_gain"], press=cal["press"])
    verts = lip_vertices(m)
    s = lipsync(t, fps=25, calibration=cal)
    closed = eng.closure_weight(s.times, CLOSURE_BILABIAL) == 1.0
    assert closed.any() and mesh_quality(m, s, t)["share"] == 1.0
    assert (s.values[closed, 4] <= 12 + 1e-3).all()
    gap = mesh_lip_gap(decode(m, s, exact=False), verts)
    np.testing.assert_allclose(gap[closed], -cal["press"] * MNS, atol=1e-4)     # pressed by exactly `press`
    # without the upper lip's response there is no hand-over: FAP 5 goes beyond 12 for nothing
    no_hand_over = {k: v for k, v in cal.items() if k != "fap4_response"}
    s0 = lipsync(t, fps=25, calibration=no_hand_over)
    gap0 = mesh_lip_gap(decode(m, s0, exact=False), verts)
    assert s0.values[closed, 4].max() > 12 + 5 and gap0[closed].max() > -cal["press"] * MNS + 5 * MNS
    # the hand-over changes only the split between the lips, not what the closure asks for
    np.testing.assert_allclose((s.values[:, 3] + s.values[:, 4])[closed],
                               (s0.values[:, 3] + s0.values[:, 4])[closed], atol=1e-3)


def test_closure_carry_keeps_an_expressions_non_lip_faps_for_what_was_dipped():
    from mpeg4fa.speech.lipsync import LIP_OPENING_FAPS, closure_carry

    original = np.zeros((7, 3))
    dipped = np.zeros((7, 3))
    original[1] = [50, 50, 0]
    dipped[1] = [50, 10, 0]              # frame 1: a closure dipped joy by 40 of 63
    lowlevel = {1: {5: -70.0, 12: 240.0, 41: 170.0, 52: -60.0}, 2: {31: 100.0}}
    out = closure_carry(original, dipped, lowlevel)
    assert out.shape == (3, 68)
    assert out[1, 11] == pytest.approx(40 / 63 * 240) and out[1, 40] == pytest.approx(40 / 63 * 170)
    assert out[1, 4] == 0 and out[1, 51] == 0 and {5, 52} <= LIP_OPENING_FAPS     # the lips are left to close
    assert not out[0].any() and not out[2].any()                # nothing dipped: nothing carried
    assert not out[:, 30].any()                                 # expression 2 was not dipped


def test_a_smile_keeps_its_corners_through_closures_on_the_default_model():
    """Joy (":-)") held over /m p b m/: inside the closures its intensity dips (the expression table opens the
    lips more than the lips can close against it), but the dipped part is carried on by joy's low-level FAPs
    without the lip-opening ones, so the mouth corner (FP 2.4) stays up: at least 70 % of its rise between the
    closures (without the carry it fell to about 0 in every closure, a smile flickering off and on), and the
    lips still close."""
    from mpeg4fa import decode, spec
    from mpeg4fa.speech.timings import Bookmark

    model = _default_model()
    cal = closure_calibration(model)
    t = generated()
    t.bookmarks = [Bookmark(0.0, "emo::-)")]
    labs = [f.label for f in spec.feature_points()]
    si = [m.name for m in model.meshes].index("Skin")
    V0 = model.deform({})[si]
    corner = int(np.argmin(np.linalg.norm(V0 - model.feature_points[labs.index("2.4")], axis=1)))
    rises = {}
    for carry in (True, False):
        s = lipsync(t, fps=25, calibration=cal, carry=carry)
        assert mesh_quality(model, s, t)["share"] == 1.0
        rise = decode(model, s, exact=False).meshes[si].points[:, corner, 1] - V0[corner, 1]
        hold = (s.times > 0.35) & (s.times < 1.6)                # joy at its full 50 (rise 0.3 s, hold 1.6 s)
        closed = np.zeros(s.n_frames, bool)
        for lab, a, b in zip(t.labels, t.start, t.end):
            if lab in ("m", "p", "b"):
                closed |= (s.times >= a) & (s.times < b)
        assert (hold & closed).sum() >= 3 and (hold & ~closed).sum() >= 5
        rises[carry] = (float(rise[hold & closed].min()), float(np.median(rise[hold & ~closed])))
    inside, outside = rises[True]
    assert outside > 2.0 and inside > 0.7 * outside, rises
    assert rises[False][0] < 0.3 * rises[False][1], rises        # what the carry prevents
