"""The embedded default face model (models/default_face.wrl.gz): structure, FAPU (D1), tables for every FAP,
viseme and expression (D5), and what the issue asks of the motion.  Expected values come from the spec
(directions from faps.csv, FAPU equations of D1) and the issue's own numbers, checked through the decoder."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa import spec

import igl  # noqa: F401  (a required dependency: imported, never skipped for)


@pytest.fixture(scope="module")
def model():
    import mpeg4fa

    return mpeg4fa.load_model(None)


@pytest.fixture(scope="module")
def scene():
    from mpeg4fa.model import default_model_path
    from mpeg4fa.scene import load

    return load(default_model_path())


def _deform(model, faps):
    from mpeg4fa.animate import deform_frame

    return [np.asarray(p, np.float64) for p in deform_frame(model, faps)]


@pytest.fixture(scope="module")
def fp_where(model, scene):
    """label -> (mesh instance, vertex) where a feature point coincides with a mesh vertex at neutral."""
    neutral = _deform(model, {})
    fdp = scene.find("FDP")[0]
    P = np.asarray(fdp.get("featurePointsCoord").get("point"))
    out = {}
    for fp in spec.feature_points():
        best = None
        for mi, V in enumerate(neutral):
            d = np.linalg.norm(V - P[fp.fdp_index], axis=1)
            i = int(np.argmin(d))
            if d[i] < 1e-3 and (best is None or d[i] < best[2]):
                best = (mi, i, d[i])
        if best is not None:
            out[fp.label] = best[:2]
    return out


def _fp(points, where, label):
    mi, i = where[label]
    return points[mi][i]


def test_fapu_in_the_documented_ranges(model):
    # D1 distances from the feature points; the brief asks for mm-like units: IRISD0 10-16, ES0 60-70, MW0 ~50
    f = model.fapu
    assert 10 <= f["IRISD0"] <= 16
    assert 60 <= f["ES0"] <= 70
    assert 44 <= f["MW0"] <= 56
    assert 25 <= f["MNS0"] <= 40 and 40 <= f["ENS0"] <= 60


def test_structure_and_every_table(scene):
    tables = scene.find("FaceDefTables")
    low = {t.get("fapID") for t in tables if t.get("fapID") >= 3}
    assert low == set(range(3, 69))
    assert {t.get("highLevelSelect") for t in tables if t.get("fapID") == 1} == set(range(1, 15))
    assert {t.get("highLevelSelect") for t in tables if t.get("fapID") == 2} == set(range(1, 7))
    for t in tables:
        for m in t.get("faceDefMesh"):
            b = np.asarray(m.get("intervalBorders"))
            assert (np.diff(b) > 0).all() and (b == 0).sum() == 1                    # D2
            k = len(m.get("coordIndex"))
            assert len(m.get("displacements")) == k * (len(b) - 1)
            if t.get("fapID") <= 2:
                assert b.tolist() == [0, 63]                                          # D5
    names = {n.def_name for n in scene.find("IndexedFaceSet")}
    assert {"Skin", "UpperTeeth", "LowerTeeth", "Tongue", "LeftSclera", "LeftIris", "RightSclera",
            "RightIris"} <= names
    skin = next(n for n in scene.find("IndexedFaceSet") if n.def_name == "Skin")
    assert 5000 <= len(skin.get("coord").get("point")) <= 20000
    assert skin.get("color") is not None
    # head, eyes and jaw are Transforms driven by FaceDefTransform (D4)
    driven = {tr.get("faceSceneGraphNode").def_name for t in tables for tr in t.get("faceDefTransform")}
    assert {"Head", "LeftEye", "RightEye", "Jaw", "LeftPupil", "RightPupil"} <= driven
    head = next(n for n in scene.find("Transform") if n.def_name == "Head")
    fdp = scene.find("FDP")[0]
    p71 = np.asarray(fdp.get("featurePointsCoord").get("point"))[spec.fdp_index("7.1")]
    assert np.allclose(head.get("center"), p71)


def test_feature_points_on_the_mesh(fp_where):
    # all points but 7.1 (top of the spine, inside the neck) are mesh vertices
    assert set(spec.FEATURE_POINT_LABELS) - set(fp_where) == {"7.1"}


TRANSLATION_FAPS = [f.id for f in spec.faps() if f.direction is not None and f.id >= 3]


@pytest.mark.parametrize("fap_id", TRANSLATION_FAPS)
def test_fap_moves_its_point_in_its_direction(model, fp_where, fap_id):
    f = spec.fap(fap_id)
    lead = "10.3" if fap_id == 67 else "10.4" if fap_id == 68 else f.fdp_point
    unit = model.fapu[f.units + "0"] / 1024.0
    neutral = _deform(model, {})
    base = _fp(neutral, fp_where, lead)
    d = np.asarray(f.direction)
    for P in (50.0, 100.0):
        moved = _fp(_deform(model, {fap_id: P}), fp_where, lead) - base
        along = float(moved @ d)
        assert along > 0.45 * P * unit, (fap_id, moved)            # in the documented direction
        assert np.linalg.norm(moved) < 1.3 * P * unit
    # ... by an amount that scales with the FAPU: a model with twice the FAPU moves twice as far (D1, D3)
    from mpeg4fa.model import FaceModel
    from mpeg4fa.scene import load
    from mpeg4fa.model import default_model_path

    if fap_id in (4, 19, 39, 53):
        m2 = FaceModel.from_scene(load(default_model_path()), fapu={k: 2 * v for k, v in model.fapu.items()})
        base2 = _fp(_deform(m2, {}), fp_where, lead)
        moved2 = _fp(_deform(m2, {fap_id: 50.0}), fp_where, lead) - base2
        moved1 = _fp(_deform(model, {fap_id: 50.0}), fp_where, lead) - base
        np.testing.assert_allclose(moved2, 2 * moved1, atol=1e-4)


def test_eyelids_close_completely(model, fp_where):
    # issue: FAP 19 = 1024 (FAP 21 = 0) brings 3.1 to 3.3 within 5 % of IRISD0; likewise FAP 20 for 3.2/3.4
    irisd0 = model.fapu["IRISD0"]
    neutral = _deform(model, {})
    for fap_id, top, bottom in ((19, "3.1", "3.3"), (20, "3.2", "3.4")):
        closed = _deform(model, {fap_id: 1024})
        gap = np.linalg.norm(_fp(closed, fp_where, top) - _fp(neutral, fp_where, bottom))
        assert gap < 0.05 * irisd0, (fap_id, gap)


def test_closed_eye_hides_the_eyeball(model, fp_where):
    """Rays from the front into the eye opening hit the lid before the eyeball when FAP 19/20 = 1024."""
    closed = _deform(model, {19: 1024, 20: 1024})
    names = [m.name for m in model.meshes]
    skin = names.index("Skin")
    Fs = np.asarray(model.meshes[skin].faces, np.int64)
    for side, sclera in ((1, "LeftSclera"), (-1, "RightSclera")):
        ei = names.index(sclera)
        Ve, Fe = closed[ei], np.asarray(model.meshes[ei].faces, np.int64)
        c = Ve.mean(axis=0)
        for dx in np.linspace(-9, 9, 7):
            for dy in np.linspace(-5, 5, 5):
                src = np.array([c[0] + dx, c[1] + dy, c[2] + 60.0])
                he = _first_hit(src, (0.0, 0.0, -1.0), Ve, Fe)
                if not np.isfinite(he):
                    continue
                hs = _first_hit(src, (0.0, 0.0, -1.0), closed[skin], Fs)
                assert hs < he, (side, dx, dy)


def _first_hit(src, direction, V, F) -> float:
    """Distance to the nearest hit of a ray on (V, F), inf if none.  (All hits: with first=True igl returns an
    uninitialised hit when the ray misses.)"""
    import igl

    h = igl.ray_mesh_intersect(np.asarray(src, np.float64), np.asarray(direction, np.float64), V, F, False)
    return min(float(x[1]) for x in h) if h else np.inf


def _sheet_open_mouth() -> dict[int, float]:
    from mpeg4fa.render.sheet import CONTEXT

    return CONTEXT[6]          # the open mouth the contact sheet shows the tongue FAPs in


_OPEN = _sheet_open_mouth()


@pytest.mark.parametrize("faps", [{3: 600}, {3: 1080}, {3: 1080, 5: -600, 52: -600}, {3: 600, 5: -600, 52: -600},
                                  {45: 256}, _OPEN | {45: 256}])
def test_open_jaw_keeps_teeth_and_tongue_behind_the_skin(model, fp_where, faps):
    """FAP 3 carries the lower teeth and tongue down behind the lip, which stays (MPEG-4: FAP 3 does not move
    the lip contour): below the decoded lower lip no rigid part may come through the chin skin.  Rays from the
    front through every lower-teeth and tongue vertex below the decoded inner lower-lip contour (the mouth
    opening is above it) must meet the skin before that part.  Also the tongue thrust (FAP 45 at +256, the
    sheet's extreme, closed and in the sheet's open mouth): its tip used to come out through the lower lip."""
    pts = _deform(model, faps)
    names = [m.name for m in model.meshes]
    si = names.index("Skin")
    S, Fs = pts[si], np.asarray(model.meshes[si].faces, np.int64)
    contour = np.array([_fp(pts, fp_where, lab) for lab in ("2.5", "2.9", "2.3", "2.8", "2.4")])
    order = np.argsort(contour[:, 0])
    cx, cy = contour[order, 0], contour[order, 1]
    top = float(S[:, 2].max()) + 10.0
    back = np.array([0.0, 0.0, -1.0])
    checked = 0
    for part in ("LowerTeeth", "Tongue"):
        pi = names.index(part)
        P, Fp = pts[pi], np.asarray(model.meshes[pi].faces, np.int64)
        below = (P[:, 0] > cx[0]) & (P[:, 0] < cx[-1]) & (P[:, 1] < np.interp(P[:, 0], cx, cy) - 1.0)
        for v in P[below]:
            src = (v[0], v[1], top)
            t_part = _first_hit(src, back, P, Fp)
            assert np.isfinite(t_part)
            t_skin = _first_hit(src, back, S, Fs)
            assert t_skin < t_part, (part, faps, v.round(2).tolist(), t_skin - t_part)
            checked += 1
    assert checked > 100           # the teeth are below the lip at these openings


def test_raised_brow_keeps_the_eye_opening_rim(model, fp_where):
    """Brows raised (FAPs 31, 33, 35 and mirrors at +256 ENS): the brow moves by about P x ENS, the skin at the
    rim of the eye opening (just above the upper-lid margin 3.1, where the lid shell meets the skin) by at most a
    fifth of that, and the lid skin between them (3.13) in between: the lid skin stretches, the opening keeps
    its shape (no band of socket shows above the lid)."""
    import igl

    ens = model.fapu["ENS0"] / 1024.0
    P = 256.0
    faps = {f: P for f in (31, 32, 33, 34, 35, 36)}
    neutral, raised = _deform(model, {}), _deform(model, faps)
    names = [m.name for m in model.meshes]
    si = names.index("Skin")
    F = np.asarray(model.meshes[si].faces, np.int64)
    brow = _fp(raised, fp_where, "4.3")[1] - _fp(neutral, fp_where, "4.3")[1]
    assert brow > 0.8 * P * ens
    lid = _fp(raised, fp_where, "3.13")[1] - _fp(neutral, fp_where, "3.13")[1]
    assert 0.0 < lid < brow
    for lab in ("3.1", "3.2"):
        m = _fp(neutral, fp_where, lab)
        src = np.array([m[0], m[1] + 2.5, m[2] + 60.0])
        hits = igl.ray_mesh_intersect(src, np.array([0.0, 0.0, -1.0]), neutral[si], F, False)
        assert hits
        fid, _, u, v = min(hits, key=lambda h: h[1])
        bary = np.array([1.0 - u - v, u, v])
        rim0, rim1 = bary @ neutral[si][F[fid]], bary @ raised[si][F[fid]]
        assert np.linalg.norm(rim1 - rim0) < 0.2 * brow, (lab, rim1 - rim0)


@pytest.mark.parametrize("fap_id", [37, 38, 61, 62])
@pytest.mark.parametrize("value", [256.0, -256.0])
def test_brow_squeeze_and_nose_stretch_leave_no_crease(model, fap_id, value):
    """At the check amplitude (256 ES / ENS) no skin triangle is squeezed to less than a quarter of its area
    (measured along its neutral normal): the fall-off is long enough that the squeezed brow or the widened
    nostril wing shows no sharp crease (formerly 0.15 at FAP 37, 0.23 at FAP 61)."""
    names = [m.name for m in model.meshes]
    si = names.index("Skin")
    F = np.asarray(model.meshes[si].faces, np.int64)
    V0, V1 = _deform(model, {})[si], _deform(model, {fap_id: value})[si]

    def normals(V):
        return np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])

    n0, n1 = normals(V0), normals(V1)
    ratio = np.einsum("ij,ij->i", n0, n1) / np.maximum(np.einsum("ij,ij->i", n0, n0), 1e-12)
    moved = np.linalg.norm(V1 - V0, axis=1)[F].max(axis=1) > 1e-6
    assert moved.any()
    assert ratio[moved].min() > 0.25, (fap_id, value, float(ratio[moved].min()))


def test_jaw_opens_and_lips_part(model, fp_where):
    mns = model.fapu["MNS0"] / 1024.0
    neutral = _deform(model, {})
    P = 400.0
    opened = _deform(model, {3: P})
    drop = _fp(neutral, fp_where, "2.1")[1] - _fp(opened, fp_where, "2.1")[1]
    assert 0.75 * P * mns < drop < 1.25 * P * mns                       # chin drops by about P x MNS
    teeth = _fp(neutral, fp_where, "9.9")[1] - _fp(opened, fp_where, "9.9")[1]
    assert teeth > 0.5 * P * mns                                        # the lower teeth are carried
    gap0 = np.linalg.norm(_fp(neutral, fp_where, "2.3") - _fp(neutral, fp_where, "2.2"))
    parted = _deform(model, {3: P, 5: -P, 52: -P})
    gap = np.linalg.norm(_fp(parted, fp_where, "2.3") - _fp(parted, fp_where, "2.2"))
    assert gap > gap0 + 0.6 * P * mns


def test_rotations_turn_the_right_way(model, fp_where):
    neutral = _deform(model, {})
    # eyeball yaw "left" (+x), pitch "down" (-y): the pupil centre moves that way (§4.2)
    for fap_id, lab, axis, sign in ((23, "3.5", 0, 1), (24, "3.6", 0, 1), (25, "3.5", 1, -1), (26, "3.6", 1, -1)):
        moved = _fp(_deform(model, {fap_id: 20000}), fp_where, lab) - _fp(neutral, fp_where, lab)
        assert sign * moved[axis] > 1.0, (fap_id, moved)
    # head: yaw left turns the nose tip to +x, pitch down lowers it, roll right tips the skull top to -x
    for fap_id, lab, axis, sign in ((49, "9.3", 0, 1), (48, "9.3", 1, -1), (50, "11.4", 0, -1)):
        moved = _fp(_deform(model, {fap_id: 10000}), fp_where, lab) - _fp(neutral, fp_where, lab)
        assert sign * moved[axis] > 2.0, (fap_id, moved)
    # tongue roll: the borders rise
    moved = _fp(_deform(model, {47: 30000}), fp_where, "6.3") - _fp(neutral, fp_where, "6.3")
    assert moved[1] > 1.0


def test_pupil_dilates_by_p_irisd(model):
    names = [m.name for m in model.meshes]
    i = names.index("LeftPupilDisc")
    n0 = _deform(model, {})[i]
    n1 = _deform(model, {29: 128})[i]
    irisd = model.fapu["IRISD0"] / 1024.0
    diam0 = np.ptp(n0[:, 0])
    diam1 = np.ptp(n1[:, 0])
    assert abs((diam1 - diam0) - 128 * irisd) < 0.05 * 128 * irisd + 1e-6


def test_visemes_and_expressions_do_something(model, fp_where):
    neutral = _deform(model, {})
    gap0 = np.linalg.norm(_fp(neutral, fp_where, "2.3") - _fp(neutral, fp_where, "2.2"))
    aa = _deform(model, {"viseme": (10, 0, 63)})
    assert np.linalg.norm(_fp(aa, fp_where, "2.3") - _fp(aa, fp_where, "2.2")) > gap0 + 8.0
    pp = _deform(model, {"viseme": (1, 0, 63)})
    assert np.linalg.norm(_fp(pp, fp_where, "2.3") - _fp(pp, fp_where, "2.2")) < gap0 + 1.0
    joy = _deform(model, {"expression": (1, 63, 0, 0)})
    assert _fp(joy, fp_where, "8.3")[1] > _fp(neutral, fp_where, "8.3")[1] + 2.0     # mouth corners up
    sad = _deform(model, {"expression": (2, 63, 0, 0)})
    assert _fp(sad, fp_where, "8.3")[1] < _fp(neutral, fp_where, "8.3")[1] - 1.0
    surprise = _deform(model, {"expression": (6, 63, 0, 0)})
    assert _fp(surprise, fp_where, "4.3")[1] > _fp(neutral, fp_where, "4.3")[1] + 5.0  # brows up


@pytest.mark.slow
def test_model_regenerates_identically(tmp_path):
    """`make model` rebuilds the committed file bit-for-bit."""
    from mpeg4fa.authoring.default_model import write_models
    from mpeg4fa.model import default_model_path

    out = write_models(tmp_path)
    assert out.read_bytes() == default_model_path().read_bytes()


# the check amplitudes: half a FAPU distance (512 units of IRISD/MNS, 256 of MW/ES/ENS), 0.2 rad
_HALF_FAPU = {"IRISD": 512.0, "MNS": 512.0, "MW": 256.0, "ES": 256.0, "ENS": 256.0, "AU": 20000.0}


def test_no_triangle_turns_over_at_half_a_fapu(model):
    """Every FAP alone at ± half a FAPU distance (or its documented bound) leaves every triangle of every
    mesh facing the way it faced (normal · neutral normal > 0): the fall-offs are wide enough for the motion
    (jaw, chin, brows, cheeks, nose, ears, eyelids, head, the mid-lip FAPs 4, 5, 8–11, 51, 52, 55–58 through
    their shared lip weights and the lip-corner FAPs 6, 7, 12, 13, 53, 54, 59, 60 through their shared
    corner weights)."""
    neutral = _deform(model, {})
    faces = [np.asarray(m.faces, np.int64) for m in model.meshes]

    def normals(P, F):
        return np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])

    n0 = [normals(P, F) for P, F in zip(neutral, faces)]
    bad = {}
    for f in spec.faps()[2:]:
        if not model.has_table(f.id):
            continue
        amp = min(_HALF_FAPU[f.units], f.documented_range[1])
        for sign in ((1.0,) if f.unidirectional else (1.0, -1.0)):
            moved = _deform(model, {f.id: sign * amp})
            flips = sum(int(np.count_nonzero(np.einsum("ij,ij->i", a, normals(P, F)) < 0))
                        for a, P, F in zip(n0, moved, faces))
            if flips:
                bad[(f.id, sign * amp)] = flips
    assert bad == {}


def test_midline_points_on_the_midline(model):
    """FDP006: the mid-line feature points sit on x = 0."""
    for lab in ("2.1", "2.2", "2.3", "2.10", "8.1", "8.2", "9.3"):
        assert abs(model.feature_points[spec.feature_point(lab).fdp_index][0]) < 1e-3, lab


@pytest.mark.parametrize("group,lead", [((5, 10, 11, 52, 57, 58), "2.3"), ((4, 8, 9, 51, 55, 56), "2.2")])
def test_equal_lip_values_move_the_lip_once(model, fp_where, group, lead):
    """The mid-lip FAPs of one lip share one widened weight (a partition of unity along and across the lip):
    all six at the same value P move the lip edge by about P x MNS and no skin vertex by much more than that
    (FAPs widened one by one would add up to several times P x MNS below or above the lip)."""
    mns = model.fapu["MNS0"] / 1024.0
    neutral = _deform(model, {})
    skin = max(range(len(neutral)), key=lambda i: len(neutral[i]))
    for P in (-128.0, -500.0):
        moved = _deform(model, {f: P for f in group})
        d = spec.fap(group[0]).direction
        along = float((_fp(moved, fp_where, lead) - _fp(neutral, fp_where, lead)) @ np.asarray(d))
        assert 0.85 * abs(P) * mns < abs(along) < 1.2 * abs(P) * mns, (P, along)
        most = float(np.max(np.linalg.norm(moved[skin] - neutral[skin], axis=1)))
        assert most < 1.2 * abs(P) * mns, (P, most / (abs(P) * mns))


@pytest.mark.parametrize("inner,outer,label", [(6, 53, "2.4"), (7, 54, "2.5"), (12, 59, "2.4"), (13, 60, "2.5")])
def test_a_mouth_corner_moves_once_with_its_inner_and_outer_fap(model, fp_where, inner, outer, label):
    """The inner (2.4/2.5) and outer (8.3/8.4) corner points lie about a millimetre apart; their FAPs share
    one corner weight: the two at the same value P move the corner point by about P × FAPU along the FAP's
    direction and no skin vertex by much more (no spike), and each alone still moves its own point the
    documented way by more than the validator's 0.2 P × FAPU (MOT002)."""
    f = spec.fap(inner)
    unit = model.fapu[f.units + "0"] / 1024.0
    d = np.asarray(f.direction)
    neutral = _deform(model, {})
    skin = max(range(len(neutral)), key=lambda i: len(neutral[i]))
    own_outer = spec.fap(outer).fdp_point
    for P in (-200.0, -60.0, 60.0, 200.0):
        both = _deform(model, {inner: P, outer: P})
        along = float((_fp(both, fp_where, label) - _fp(neutral, fp_where, label)) @ d) * np.sign(P)
        assert 0.85 * abs(P) * unit < along < 1.15 * abs(P) * unit, (P, along / (abs(P) * unit))
        most = float(np.max(np.linalg.norm(both[skin] - neutral[skin], axis=1)))
        assert most < 1.25 * abs(P) * unit, (P, most / (abs(P) * unit))
        for fap_id, lab in ((inner, label), (outer, own_outer)):
            alone = _deform(model, {fap_id: P})
            a1 = float((_fp(alone, fp_where, lab) - _fp(neutral, fp_where, lab)) @ d) * np.sign(P)
            assert a1 > 0.2 * abs(P) * unit, (fap_id, P)


@pytest.mark.parametrize("fap_id,sign", [(4, -1), (8, -1), (9, -1), (51, -1), (55, -1), (56, -1),
                                         (5, 1), (10, 1), (11, 1), (52, 1), (57, 1), (58, 1)])
def test_a_pressed_lip_pushes_the_other_lip(model, fp_where, fap_id, sign):
    """Lip FAPs pressed into the other lip (positive values; the neutral lips touch, MPEG4-FBA.md §4.3)
    compress both lips beyond contact (24 units, ``press_from``): at P = 512 the lead point still moves the
    documented way (down for the upper-lip FAPs, sign −1; up for the lower-lip ones) by more than 0.2 P × MNS
    (MOT002's bound), yet no inner-lip pair (2.2/2.3, 2.6/2.8, 2.7/2.9) ends crossed by more than 2 % of MNS0
    (MOT006's tolerance); below contact (P = 20) the other lip does not move."""
    mns0 = model.fapu["MNS0"]
    mns = mns0 / 1024.0
    lead = spec.fap(fap_id).fdp_point
    neutral = _deform(model, {})
    pressed = _deform(model, {fap_id: 512.0})
    along = sign * (_fp(pressed, fp_where, lead)[1] - _fp(neutral, fp_where, lead)[1])
    assert along > 0.2 * 512 * mns, along
    for up, low in (("2.2", "2.3"), ("2.6", "2.8"), ("2.7", "2.9")):
        gap = _fp(pressed, fp_where, up)[1] - _fp(pressed, fp_where, low)[1]
        assert gap > -0.02 * mns0, (up, low, gap)
    light = _deform(model, {fap_id: 20.0})
    for other in (("2.3", "2.8", "2.9") if sign < 0 else ("2.2", "2.6", "2.7")):
        assert np.linalg.norm(_fp(light, fp_where, other) - _fp(neutral, fp_where, other)) < 1e-3, other


@pytest.mark.parametrize("azimuth", [0.0, 35.0, -35.0])
def test_closed_neutral_mouth_hides_the_teeth_at_the_corners(model, fp_where, azimuth):
    """Neutral face (lips in contact, MPEG4-FBA.md §4.3): looking at a mouth corner from the front or from
    the three-quarter view (35 degrees either side, the renderer's view), rays aimed at the teeth behind
    the corner meet the skin first.  The lips meet all the way to the commissure, leaving only the lip
    line itself (a gap under 0.3 mm either side of it, as in the middle of the mouth); a window of rays
    ±0.3..1.5 mm off the lip line, 8 mm either side of each corner, is checked.  Without the skin the same
    rays do reach the teeth (the window really looks at them)."""
    pts = _deform(model, {})
    names = [m.name for m in model.meshes]
    si = names.index("Skin")
    S, Fs = pts[si], np.asarray(model.meshes[si].faces, np.int64)
    teeth = [(pts[names.index(n)], np.asarray(model.meshes[names.index(n)].faces, np.int64))
             for n in ("UpperTeeth", "LowerTeeth")]
    y_line = 0.5 * (_fp(pts, fp_where, "2.2")[1] + _fp(pts, fp_where, "2.3")[1])
    a = np.radians(azimuth)
    toward = np.array([np.sin(a), 0.0, np.cos(a)])            # toward the camera
    right = np.cross(-toward, np.array([0.0, 1.0, 0.0]))
    offsets = np.concatenate([np.arange(-1.5, -0.29, 0.15), np.arange(0.3, 1.51, 0.15)])
    corners = [lab for lab in ("2.4", "2.5")                  # inner lip corners; the near one(s) only
               if azimuth == 0.0 or np.sign(_fp(pts, fp_where, lab)[0]) == np.sign(azimuth)]
    seen = blocked = 0
    for lab in corners:
        c = _fp(pts, fp_where, lab).copy()
        c[1] = y_line
        for v in offsets:
            for u in np.arange(-8.0, 8.01, 0.5):
                src = c + u * right + v * np.array([0.0, 1.0, 0.0]) + 150.0 * toward
                t_teeth = min(_first_hit(src, -toward, V, F) for V, F in teeth)
                if not np.isfinite(t_teeth):
                    continue
                seen += 1
                t_skin = _first_hit(src, -toward, S, Fs)
                assert t_skin < t_teeth, (lab, azimuth, round(float(u), 2), round(float(v), 2))
                blocked += 1
    assert seen > 40 and blocked == seen


def _skin(model):
    names = [m.name for m in model.meshes]
    si = names.index("Skin")
    return si, np.asarray(model.meshes[si].faces, np.int64)


def _area_ratio(V0, V1, F):
    """Per triangle: its area after the motion measured along its neutral normal, over its neutral area (<= 0:
    turned over)."""
    n0 = np.cross(V0[F[:, 1]] - V0[F[:, 0]], V0[F[:, 2]] - V0[F[:, 0]])
    n1 = np.cross(V1[F[:, 1]] - V1[F[:, 0]], V1[F[:, 2]] - V1[F[:, 0]])
    return np.einsum("ij,ij->i", n0, n1) / np.maximum(np.einsum("ij,ij->i", n0, n0), 1e-12)


@pytest.mark.parametrize("fap_id", [31, 32, 33, 34, 35, 36])
def test_lowered_brow_keeps_the_eye_corners_and_the_rim(model, fp_where, fap_id):
    """A brow lowered by 112 ENS (what -256 moved it before issue #19 made the lowering FAPU-faithful to -200; the
    extremes test measures beyond) comes down (the lead point by more than 0.3 x 64 ENS units) and bunches the
    skin above the eye, but no triangle within one IRISD0 of an eye corner (3.7, 3.8, 3.11, 3.12) shrinks below
    0.35 of its area (formerly 0.04 at FAP 33/34) and the rim of the eye opening just above the upper-lid margin
    (3.1 / 3.2) moves by less than a fifth of the brow (formerly pulled down with it over the iris)."""
    import igl

    si, F = _skin(model)
    ens = model.fapu["ENS0"] / 1024.0
    neutral, lowered = _deform(model, {}), _deform(model, {fap_id: -112.0})
    lead = spec.fap(fap_id).fdp_point
    brow = _fp(lowered, fp_where, lead)[1] - _fp(neutral, fp_where, lead)[1]
    assert brow < -0.3 * 64.0 * ens, brow
    V0, V1 = neutral[si], lowered[si]
    centre = V0[F].mean(axis=1)
    near = np.zeros(len(F), bool)
    for lab in ("3.7", "3.8", "3.11", "3.12"):
        near |= np.linalg.norm(centre - _fp(neutral, fp_where, lab), axis=1) < model.fapu["IRISD0"]
    assert near.sum() > 20
    ratio = _area_ratio(V0, V1, F)
    assert ratio[near].min() > 0.35, float(ratio[near].min())
    assert ratio.min() > 0.25, float(ratio.min())
    lab = "3.1" if fap_id % 2 else "3.2"
    m = _fp(neutral, fp_where, lab)
    src = np.array([m[0], m[1] + 2.5, m[2] + 60.0])
    hits = igl.ray_mesh_intersect(src, np.array([0.0, 0.0, -1.0]), V0, F, False)
    assert hits
    fid, _, u, v = min(hits, key=lambda h: h[1])
    bary = np.array([1.0 - u - v, u, v])
    rim = np.linalg.norm(bary @ V1[F[fid]] - bary @ V0[F[fid]])
    assert rim < 0.2 * abs(brow), (rim, brow)


def test_all_brows_lowered_turn_no_triangle_over(model):
    """FAPs 31-36 together at -112 ENS (the whole brows lowered as far as -256 did before issue #19): no skin
    triangle turns over (formerly some did, down to -0.76 of their area)."""
    si, F = _skin(model)
    V0 = _deform(model, {})[si]
    V1 = _deform(model, {f: -112.0 for f in range(31, 37)})[si]
    assert _area_ratio(V0, V1, F).min() > 0.0


# (136 and 158 ES: as far as +-256 and +-512 moved the brows before issue #19 made the squeeze FAPU-faithful)
@pytest.mark.parametrize("value", [136.0, -136.0, 158.0, -158.0])
def test_both_brows_squeezed_together_fold_no_skin(model, value):
    """37 and 38 together (both brows drawn towards the nose, or apart): the skin between the inner brow ends
    (only 2 x 15 mm from the mid-line) compresses, but no triangle turns over, and at +-256 none is squeezed
    below 15 % of its area (formerly each weight was widened alone past the mid-line and the two folded the skin
    into a zigzag: area ratio -0.33 at +256, -1.67 at +512)."""
    si, F = _skin(model)
    V0 = _deform(model, {})[si]
    ratio = _area_ratio(V0, _deform(model, {37: value, 38: value})[si], F)
    assert ratio.min() > (0.15 if abs(value) <= 136 else 0.0), float(ratio.min())


@pytest.mark.parametrize("fap_id", [37, 38])
def test_brow_squeeze_fades_out_below_the_hairline(model, fp_where, fap_id):
    """A brow squeezed at +256 ES moves its inner end along the recipe's trajectory (facedefs/faps.toml: full rate
    to 200 ES since issue #19 (FAPU fidelity to +-200), then a quarter, i.e. 200 + (256 - 200) / 4 = 214 ES), and the skin of the upper forehead (the
    upper half between the brow's inner end and the hairline point 11.1, within 0.25 ES0 of the mid-line) by
    less than a tenth of that: the fold between the brows fades out upward instead of running as a crease up to
    the hairline (formerly two thirds of the brow's motion halfway up)."""
    si, _ = _skin(model)
    es = model.fapu["ES0"] / 1024.0
    neutral, squeezed = _deform(model, {}), _deform(model, {fap_id: 256.0})
    lead = spec.fap(fap_id).fdp_point
    brow = np.linalg.norm(_fp(squeezed, fp_where, lead) - _fp(neutral, fp_where, lead))
    assert 0.8 * 214.0 * es < brow < 1.2 * 214.0 * es
    V0, V1 = neutral[si], squeezed[si]
    top = _fp(neutral, fp_where, "11.1")
    y0 = 0.5 * (_fp(neutral, fp_where, lead)[1] + top[1])
    upper = (V0[:, 1] > y0) & (V0[:, 1] < top[1]) & (np.abs(V0[:, 0]) < 0.25 * model.fapu["ES0"]) & (
        V0[:, 2] > top[2] - 0.3 * model.fapu["ES0"])
    assert upper.sum() > 10
    assert np.linalg.norm(V1 - V0, axis=1)[upper].max() < 0.1 * brow


@pytest.mark.parametrize("value", [256.0, -256.0])
def test_nose_stretch_flares_the_wing_without_a_tongue_of_skin(model, value):
    """61/62 at +-256 ENS: the nostril point moves along the recipe's trajectory (facedefs/faps.toml: full rate to
    200 ENS since issue #19, then a quarter: 200 + 56 / 4 = 214 ENS); at +-112 ENS (as far as +-256 moved it
    before), the skin that moves more than 1 mm stays within the recipe's
    radius (0.3 ES0) of it, and the two sides reach alike (formerly 12.6 mm at full rate, and the fold-free
    widening ran out along the motion in a tongue of skin to the face's edge: 54 mm on the right, 34 on the left)."""
    si, _ = _skin(model)
    labs = [f.label for f in spec.feature_points()]
    V0 = _deform(model, {})[si]
    ens = model.fapu["ENS0"] / 1024.0
    reach = []
    for fap in (61, 62):
        lead = model.feature_points[labs.index(spec.fap(fap).fdp_point)]
        mv = np.linalg.norm(_deform(model, {fap: value})[si] - V0, axis=1)
        far = np.linalg.norm(V0 - lead, axis=1)
        assert 0.8 * 214 * ens < mv[np.argmin(far)] < 1.2 * 214 * ens
        mv = np.linalg.norm(_deform(model, {fap: np.sign(value) * 112.0})[si] - V0, axis=1)
        reach.append(float(far[mv > 1.0].max()))
    assert max(reach) < 0.3 * model.fapu["ES0"], reach
    # (1.6: at 112 ENS the table interpolates towards the check amplitude's wider, fold-free shape, which the
    # two sides' meshes widen a little differently; 1.5 before issue #19 moved the saturation to 200)
    assert max(reach) < 1.6 * min(reach), reach


def test_open_aa_mouth_leaves_the_chin_smooth(model):
    """The "aa" viseme's low-level values (facedefs/highlevel.toml: the jaw open 520 and the lower lip lowered
    500 to follow it): no skin triangle below the lower lip (y < -100 mm) is squeezed below 30 % of its area
    (formerly 13 %: the lower lip's weight ended on the curve of the chin, which it dragged into a notch
    against the still neck; 4.5 % for the lower lip lowered alone)."""
    import tomllib
    from pathlib import Path

    table = tomllib.loads((Path(__file__).resolve().parents[1] / "facedefs" / "highlevel.toml").read_text())
    aa = next(v for v in table["viseme"].values() if v["name"] == "aa")
    si, F = _skin(model)
    V0 = _deform(model, {})[si]
    below = V0[F].mean(axis=1)[:, 1] < -100.0
    for pose in ({int(k): float(v) for k, v in aa["faps"].items()},
                 {int(k): float(v) for k, v in aa["faps"].items() if int(k) != 3}):
        ratio = _area_ratio(V0, _deform(model, pose)[si], F)
        assert ratio[below].min() > 0.3, float(ratio[below].min())


@pytest.mark.parametrize("faps", [{16: -512.0}, {17: -512.0}, {16: -1080.0}, {17: -1080.0}])
def test_lips_pulled_back_stay_in_front_of_the_teeth(model, faps):
    """push_b_lip / push_t_lip pulled back (negative) move the closed lips in depth: they press against the
    teeth (full rate to -224 / -160 MNS, then a twentieth: facedefs/faps.toml) instead of passing through them.
    Rays from the front through the teeth (away from the lip line, where the closed lips cover them) meet the
    skin first (formerly 13 and 30 teeth vertices showed through at -512, 23 and 52 at -900)."""
    names = [m.name for m in model.meshes]
    si = names.index("Skin")
    labs = [f.label for f in spec.feature_points()]
    y_line = 0.5 * (model.feature_points[labs.index("2.2")][1] + model.feature_points[labs.index("2.3")][1])
    P0, P = _deform(model, {}), _deform(model, faps)
    S, Fs = P[si], np.asarray(model.meshes[si].faces, np.int64)
    checked = 0
    for part in ("UpperTeeth", "LowerTeeth"):
        pi = names.index(part)
        T, Ft = P[pi], np.asarray(model.meshes[pi].faces, np.int64)
        covered = (np.abs(P0[pi][:, 1] - y_line) > 1.5) & (T[:, 2] > 80)
        for v in T[covered][::3]:
            src = (v[0], v[1], 200.0)
            t_tooth = _first_hit(src, (0.0, 0.0, -1.0), T, Ft)
            if np.isfinite(t_tooth):
                assert _first_hit(src, (0.0, 0.0, -1.0), S, Fs) < t_tooth, (part, faps, v.round(2).tolist())
                checked += 1
    assert checked > 50


@pytest.mark.parametrize("fap_id", [27, 28])
def test_thrust_eyeball_keeps_the_lids_draped_over_it(model, fp_where, fap_id):
    """thrust_l/r_eyeball at +256 ES: the pupil comes forward along the recipe's trajectory (full rate to 100 ES
    since issue #19, then a quarter: 100 + 156 / 4 = 139 ES), and the lids come with it: every sclera vertex that the lids hide in
    the neutral face (a ray from the front meets the skin first) is still hidden (formerly the eyeball moved
    15.75 mm out of its socket through the lids, a FaceDefTransform translation that cannot saturate); the ray
    test at 112 ES, as far as +256 moved it before issue #19."""
    names = [m.name for m in model.meshes]
    si = names.index("Skin")
    sc = names.index(("Left" if fap_id == 27 else "Right") + "Sclera")
    es = model.fapu["ES0"] / 1024.0
    P0, P1 = _deform(model, {}), _deform(model, {fap_id: 256.0})
    lead = spec.fap(fap_id).fdp_point
    moved = _fp(P1, fp_where, lead)[2] - _fp(P0, fp_where, lead)[2]
    assert 0.9 * 139 * es < moved < 1.1 * 139 * es
    P1 = _deform(model, {fap_id: 112.0})      # the lids: as far forward as +256 moved the eyeball before #19
    Fs, Fe = np.asarray(model.meshes[si].faces, np.int64), np.asarray(model.meshes[sc].faces, np.int64)
    hidden = 0
    for k in range(0, len(P0[sc]), 4):
        v0, v1 = P0[sc][k], P1[sc][k]
        src0, src1 = (v0[0], v0[1], 200.0), (v1[0], v1[1], 200.0)
        back = (0.0, 0.0, -1.0)
        if _first_hit(src0, back, P0[si], Fs) < _first_hit(src0, back, P0[sc], Fe) - 0.05:
            hidden += 1
            assert _first_hit(src1, back, P1[si], Fs) < _first_hit(src1, back, P1[sc], Fe), (fap_id, v1.round(2))
    assert hidden > 20


@pytest.mark.parametrize("fap_id,corner", [(41, "3.7"), (42, "3.12")])
def test_lifted_cheek_leaves_the_eye_corner_uncreased(model, fap_id, corner):
    """lift_l/r_cheek at +256 ENS: the cheek point rises along the recipe's trajectory (full rate to 200 ENS
    since issue #19, then a fifth: 200 + 56 / 5 = 211 ENS) and no skin triangle within 1.5 IRISD0 of the eye's outer corner is
    squeezed below 15 % of its area (formerly the cheek rose 12.6 mm into the lower lid and creased the skin from
    the corner to the temple: 6.5 % and 1.5 %)."""
    si, F = _skin(model)
    labs = [f.label for f in spec.feature_points()]
    V0, V1 = _deform(model, {})[si], _deform(model, {fap_id: 256.0})[si]
    lead = model.feature_points[labs.index(spec.fap(fap_id).fdp_point)]
    rise = (V1 - V0)[np.argmin(np.linalg.norm(V0 - lead, axis=1)), 1]
    ens = model.fapu["ENS0"] / 1024.0
    assert 0.8 * 211 * ens < rise < 1.2 * 211 * ens
    V1 = _deform(model, {fap_id: 128.0})[si]     # the crease: as far up as +256 lifted it before issue #19
    near = np.linalg.norm(V0[F].mean(axis=1) - model.feature_points[labs.index(corner)], axis=1) < 1.5 * model.fapu["IRISD0"]
    assert _area_ratio(V0, V1, F)[near].min() > 0.15
