"""DECISIONS.md worked examples D5–D17 for the decoder core (numbers from the decision text)."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa import decode
from mpeg4fa.errors import ValidationError
from mpeg4fa.fap import parse_fap
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import (D1_POINTS, face_def_mesh, face_def_tables, face_def_transform, face_scene,
                                 feature_points_array, indexed_face_set, shape, transform)
from mpeg4fa.scene import parse

FP = feature_points_array(D1_POINTS)
UNIT_FAPU = {"ES0": 1024, "IRISD0": 1024, "ENS0": 1024, "MNS0": 1024, "MW0": 1024}  # every length FAPU = 1


def _mesh(n=12):
    pts = np.zeros((n, 3))
    pts[:, 0] = np.arange(n)
    return indexed_face_set(pts, [0, 1, 2, -1])


def _tab(ifs, fap, select=None, borders=(0, 63), vertex=0, d=(0, 1, 0)):
    n_int = len(borders) - 1
    return face_def_tables(fap, select, meshes=[face_def_mesh(ifs, borders, [vertex], [d] * n_int)])


def _delta(anim, vertex, frame=0):
    return anim.meshes[0].points[frame, vertex] - np.array([vertex, 0, 0])


# ---------------------------------------------------------------- D5
def _d5_model():
    ifs = _mesh()
    tabs = [_tab(ifs, 1, 1, vertex=7, d=(0, 0.01, 0)), _tab(ifs, 1, 10, vertex=7, d=(0, -0.02, 0)),
            _tab(ifs, 2, 1, vertex=3, d=(0.002, 0.001, 0)), _tab(ifs, 2, 6, vertex=3, d=(0, 0.004, 0)),
            _tab(ifs, 5, borders=(0, 1000), vertex=3, d=(0, 0.0001, 0))]
    return FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)]), fapu=UNIT_FAPU)


def _hl(vis=None, expr=None, faps=None, n=1):
    st = FapStream.empty(n)
    if vis is not None:
        st.mask[0, 0] = True
        st.viseme[0] = vis
    if expr is not None:
        st.mask[0, 1] = True
        st.expression[0] = expr
    for f, v in (faps or {}).items():
        st.set_fap(f, v, 0)
    return st


def test_d5_viseme_blend():
    m = _d5_model()
    a = decode(m, _hl(vis=(1, 10, 40, 0)))
    # PP: 40 × (0, 0.01, 0) = (0, 0.4, 0); aa: 23 × (0, −0.02, 0) = (0, −0.46, 0)
    np.testing.assert_allclose(_delta(a, 7), (0, -0.06, 0), atol=1e-6)
    # highlevel_amplitude="unit": P = 40/63 and 23/63
    u = decode(m, _hl(vis=(1, 10, 40, 0)), highlevel_amplitude="unit")
    np.testing.assert_allclose(_delta(u, 7), (0, 40 / 63 * 0.01 - 23 / 63 * 0.02, 0), atol=1e-7)
    # v1 = v2: the table applies twice, with b and 63 − b: 63 × 0.01
    np.testing.assert_allclose(_delta(decode(m, _hl(vis=(1, 1, 40, 0))), 7), (0, 0.63, 0), atol=1e-6)
    # select 0 applies nothing
    np.testing.assert_allclose(_delta(decode(m, _hl(vis=(0, 0, 40, 0))), 7), (0, 0, 0), atol=0)


def test_d5_expressions_and_low_level_add():
    m = _d5_model()
    a = decode(m, _hl(expr=(1, 63, 6, 20, 0, 0)))
    np.testing.assert_allclose(_delta(a, 3), (0.126, 0.143, 0), atol=1e-6)
    b = decode(m, _hl(expr=(1, 63, 6, 20, 0, 0), faps={5: 100}))   # FAP 5 adds (0, 0.01, 0)
    np.testing.assert_allclose(_delta(b, 3), (0.126, 0.153, 0), atol=1e-6)


def test_d5_never_selected_tables_and_fap_units_do_not_apply():
    ifs = _mesh()
    tabs = [_tab(ifs, 1, 15, vertex=1), _tab(ifs, 2, 0, vertex=2), _tab(ifs, 3, 99, borders=(0, 10), vertex=4)]
    m = FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)]))
    assert sum(w.code == "D5" for w in m.warnings) == 2
    assert m.has_table(3) and not m.has_table(1, 15) and not m.has_table(2, 0)
    a = decode(m, _hl(faps={3: 10}))          # highLevelSelect 99 ignored for fapID 3; s = MNS = 30/1024
    np.testing.assert_allclose(_delta(a, 4), (0, 10 * 30 / 1024, 0), atol=1e-7)


# ---------------------------------------------------------------- D6
def _d6_model():
    ifs = _mesh()
    tabs = [_tab(ifs, 3, borders=(0, 5000), vertex=0), _tab(ifs, 19, borders=(-2000, 0, 2000), vertex=1)]
    return FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)]))


def _d6_stream():
    st = FapStream(fps=25.0, frame_numbers=np.array([0, 1, 2, 4]), mask=np.zeros((4, 68), bool),
                   values=np.zeros((4, 68), np.float32), viseme=np.zeros((4, 4), np.int16),
                   expression=np.zeros((4, 6), np.int16))
    st.set_fap(3, 100, 0)
    st.set_fap(3, 400, 3)
    st.set_fap(19, 300, 2)
    return st


@pytest.mark.parametrize("policy,f3,f19", [
    ("hold", (100, 100, 100, 400), (0, 0, 300, 300)),
    ("zero", (100, 0, 0, 400), (0, 0, 300, 0)),
    ("interpolate", (100, 175, 250, 400), (300, 300, 300, 300)),
])
def test_d6_policies(policy, f3, f19):
    a = decode(_d6_model(), _d6_stream(), unmasked=policy, table_units="model")
    np.testing.assert_allclose(a.times, (0, 0.04, 0.08, 0.16))
    assert list(a.frame_numbers) == [0, 1, 2, 4]
    np.testing.assert_allclose(a.meshes[0].points[:, 0, 1], f3, atol=1e-4)
    np.testing.assert_allclose(a.meshes[0].points[:, 1, 1], f19, atol=1e-4)


# ---------------------------------------------------------------- D7
@pytest.mark.parametrize("mode,filled", [
    (True, {7: 120, 51: -50, 53: 120, 54: 120}), ("lr", {7: 120}), ("io", {51: -50, 53: 120}), (False, {}),
])
def test_d7_mirror_passes(mode, filled):
    ifs = _mesh()
    faps = (4, 6, 7, 51, 53, 54)
    tabs = [_tab(ifs, f, borders=(-1000, 0, 1000), vertex=i, d=(0, 1, 0)) for i, f in enumerate(faps)]
    m = FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)]))
    st = FapStream.empty(3)
    st.set_fap(6, 120)
    st.set_fap(4, -50)
    a = decode(m, st, mirror=mode, table_units="model")
    for i, f in enumerate(faps):
        want = {4: -50, 6: 120}.get(f, filled.get(f, 0))
        np.testing.assert_allclose(a.meshes[0].points[:, i, 1], want, atol=1e-4, err_msg=f"FAP {f}")


# ---------------------------------------------------------------- D8 / D9 (from VRML text)
def _pts_text():
    return ", ".join(" ".join(f"{v:g}" for v in p) for p in FP)


D9_TEXT = """#VRML V2.0 utf8
Face {
  fdp FDP {
    featurePointsCoord Coordinate { point [ %s ] }
    faceDefTables [
      FaceDefTables { fapID 3 faceDefMesh [
        FaceDefMesh {
          faceSceneGraphNode DEF Jaw IndexedFaceSet {
            coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 -1 ] }
          intervalBorders [ 0 1000 ] coordIndex [ 0 ] displacements [ 0 -0.001 0 ] } ] } ]
    faceSceneGraph [ Transform { translation 0 1 0 children [ Shape { geometry USE Jaw } ] } ]
  }
}
"""


def test_d9_worked_example():
    m = FaceModel.from_scene(parse(D9_TEXT % _pts_text(), "face.wrl"))
    st = FapStream.empty(1)
    st.set_fap(3, 512)
    a = decode(m, st)
    assert a.meshes[0].name == "Jaw"
    np.testing.assert_allclose(a.meshes[0].points[0], [(0, 0.985, 0), (1, 1, 0), (0, 2, 0)], atol=1e-6)
    np.testing.assert_array_equal(a.meshes[0].faces, [[0, 1, 2]])


def test_d9_face_option_and_use_under_two_chains():
    ifs = _mesh(3)
    t1 = transform([shape(ifs)], translation=(0, 1, 0))
    t2 = transform([shape(ifs)], translation=(5, 0, 0), scale=(2, 2, 2))
    tab = _tab(ifs, 3, borders=(0, 1000), vertex=0, d=(0, -0.001, 0))
    sc = face_scene(FP, [tab], [t1, t2], face_def="Alice")
    m = FaceModel.from_scene(sc, face="Alice")
    st = FapStream.empty(1)
    st.set_fap(3, 512)
    a = decode(m, st)
    assert len(a.meshes) == 2 and a.meshes[0].coord == a.meshes[1].coord == 0
    np.testing.assert_allclose(a.meshes[0].points[0, 0], (0, 0.985, 0), atol=1e-6)
    np.testing.assert_allclose(a.meshes[1].points[0, 0], (5, -0.03, 0), atol=1e-6)   # 2 × (0, −0.015, 0) + (5,0,0)
    with pytest.raises(ValidationError, match="Bob"):
        FaceModel.from_scene(sc, face="Bob")


def test_d8_fit_warning_and_error():
    text = (D9_TEXT % _pts_text()).replace("Face {\n", "Face {\n  fit FIT { FAPs [ 3 4 -1 ] Graph [ 3 4 ] }\n")
    m = FaceModel.from_scene(parse(text, "face.wrl"))
    fit_w = [w for w in m.warnings if w.code == "D8"]
    assert len(fit_w) == 1
    assert str(fit_w[0]) == ("face.wrl:3:7: warning: FIT is parsed but ignored (evaluation rule not confirmed; "
                             "DECISIONS.md D8)")
    st = FapStream.empty(1)
    st.set_fap(3, 512)
    plain = FaceModel.from_scene(parse(D9_TEXT % _pts_text(), "face.wrl"))
    np.testing.assert_array_equal(decode(m, st).meshes[0].points, decode(plain, st).meshes[0].points)
    assert any(w.code == "D8" for w in decode(m, st).warnings)
    with pytest.raises(ValidationError, match="D8"):
        FaceModel.from_scene(parse(text, "face.wrl"), fit="error")


# ---------------------------------------------------------------- D10
def test_d10_ranges_on_streams_made_in_code():
    m = _d6_model()
    for p, ok in ((5000, True), (-100, True), (8000, False)):
        st = FapStream.empty(1)
        st.set_fap(3, p)
        if ok:
            a = decode(m, st)
            assert any("documented range" in w.message for w in a.warnings)
            with pytest.raises(ValidationError):
                decode(m, st, range_check="strict")
        else:
            with pytest.raises(ValidationError):
                decode(m, st)
            decode(m, st, range_check="lenient")
    st = FapStream.empty(1)
    st.set_fap(3, np.nan)
    with pytest.raises(ValidationError, match="finite"):
        decode(m, st)


# ---------------------------------------------------------------- D11
def test_d11_missing_viseme_warning():
    ifs = _mesh(16)
    tabs = [_tab(ifs, 1, v, vertex=v, d=(0, 0.01, 0)) for v in range(1, 14)]
    m = FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)], source="face.wrl"))
    lines = ["2.1 talk 25 31"]
    mask_v = "1 " + " ".join(["0"] * 67)
    mask_0 = " ".join(["0"] * 68)
    for k in range(31):
        if k == 30:
            lines += [mask_v, "30 14 1 50 0"]
        else:
            lines += [mask_0, str(k)]
    st = parse_fap("\n".join(lines) + "\n", "talk.fap")
    a = decode(m, st)
    # table (1, 1) applied with P = 63 − 50 = 13; viseme 14 contributes nothing
    np.testing.assert_allclose(_delta(a, 1, frame=30), (0, 0.13, 0), atol=1e-6)
    d11 = [w for w in a.warnings if w.code == "D11"]
    assert len(d11) == 1
    assert d11[0].location().startswith("talk.fap:63:")
    assert d11[0].message == ("viseme 14 (ou) has no FaceDefTables in face.wrl; it has no effect (first used in "
                              "frame 30)")


def test_d11_low_level_and_expression():
    m = _d6_model()
    st = FapStream.empty(3)
    st.set_fap(48, 0, 0)
    st.set_fap(48, 500, 2)
    st.mask[1, 1] = True
    st.expression[1] = (3, 10, 0, 0, 0, 0)
    msgs = [w.message for w in decode(m, st).warnings if w.code == "D11"]
    assert "FAP 48 (head_pitch) has no FaceDefTables in <code>; it has no effect (first used in frame 2)" in msgs
    assert any(s.startswith("expression 3 (anger)") and "frame 1" in s for s in msgs)


# ---------------------------------------------------------------- D12
def test_d12_feature_point_counts():
    m68 = FaceModel.from_scene(face_scene(FP[:68]))
    assert m68.fp_present.sum() == 68 and "MNS0" not in m68.fapu_errors and m68.fapu["MNS0"] == 30
    assert np.isnan(m68.feature_points[68:]).all()
    ifs = _mesh()
    m60 = FaceModel.from_scene(face_scene(FP[:60], [_tab(ifs, 3, borders=(0, 10))], [shape(ifs)]))
    st = FapStream.empty(1)
    st.set_fap(3, 5)
    with pytest.raises(ValidationError) as ei:
        decode(m60, st)
    assert ei.value.msg == "ENS0 and MNS0 need feature point 9.15 (fdp_index 67); featurePointsCoord has 60 points"
    np.testing.assert_allclose(decode(m60, st, table_units="model").meshes[0].points[0, 0], (0, 5, 0))
    # D1: the model needs MNS (its FAP 3 table is in FAPU units), so it does not decode whatever the stream
    # holds, until the FAPU is given explicitly or the tables are read in model units
    st0 = FapStream.empty(2)
    st0.set_fap(3, 0.0)
    st0.set_fap(49, 1000.0)
    with pytest.raises(ValidationError, match="9.15"):
        decode(m60, st0)
    with pytest.raises(ValidationError, match="9.15"):
        m60.deform({49: 5.0})
    fapu = {"ES0": 69, "IRISD0": 16, "ENS0": 51, "MNS0": 30, "MW0": 50}
    explicit = FaceModel.from_scene(face_scene(FP[:60], [_tab(ifs, 3, borders=(0, 10))], [shape(ifs)]), fapu=fapu)
    np.testing.assert_array_equal(decode(explicit, st0).meshes[0].points[1], explicit.neutral_points()[0])
    with pytest.raises(ValidationError, match="85 points"):
        FaceModel.from_scene(face_scene(np.zeros((85, 3))))


# ---------------------------------------------------------------- D13
def test_d13_several_tables_add_and_compose():
    ifs = _mesh(3)
    tr = transform([shape(ifs)])
    t1 = _tab(ifs, 3, borders=(0, 1000), vertex=0, d=(0, -0.001, 0))
    t2 = face_def_tables(3, transforms=[face_def_transform(tr, field_id=3, translation=(0, 0, 0.01))])
    t3 = _tab(ifs, 3, borders=(0, 1000), vertex=0, d=(0.001, 0, 0))
    m = FaceModel.from_scene(face_scene(FP, [t1, t2, t3], [tr]))
    st = FapStream.empty(1)
    st.set_fap(3, 512)
    a = decode(m, st)
    mns = 30 / 1024
    np.testing.assert_allclose(a.meshes[0].points[0, 0], (512 * mns * 0.001, -512 * mns * 0.001, 0.15), atol=1e-6)


# ---------------------------------------------------------------- D16
def test_d16_init_face_has_no_effect():
    ifs = _mesh()
    m = FaceModel.from_scene(face_scene(FP, [_tab(ifs, 2, 1, vertex=3, d=(0.002, 0.001, 0))], [shape(ifs)]))
    st = FapStream.empty(2)
    st.mask[0, 1] = True
    st.expression[0] = (1, 63, 0, 0, 1, 0)
    hold = decode(m, st)
    np.testing.assert_allclose(_delta(hold, 3, 0), (0.126, 0.063, 0), atol=1e-6)
    np.testing.assert_allclose(_delta(hold, 3, 1), (0.126, 0.063, 0), atol=1e-6)
    assert sum(w.code == "D16" and w.severity == "info" for w in hold.warnings) == 1
    zero = decode(m, st, unmasked="zero")
    np.testing.assert_allclose(_delta(zero, 3, 1), (0, 0, 0), atol=0)


# ---------------------------------------------------------------- D17
def test_d17_scene_fap_node():
    ifs = _mesh()
    tabs = [_tab(ifs, 3, borders=(0, 1000), vertex=0), _tab(ifs, 53, borders=(0, 1000), vertex=1),
            _tab(ifs, 6, borders=(0, 1000), vertex=2), _tab(ifs, 10, borders=(0, 1000), vertex=4)]
    for fap_text, want in (("open_jaw 512 stretch_l_cornerlip 100", {0: 512, 1: 100}),
                           ("raise_b_lip_lm 40", {4: 40})):
        sc = parse("#VRML V2.0 utf8\nFace { fap FAP { %s } }\n" % fap_text, "face.wrl")
        fap_node = sc.roots[0].fields["fap"]
        s2 = face_scene(FP, tabs, [shape(ifs)], fap=fap_node)
        m = FaceModel.from_scene(s2)
        a = decode(m, None, table_units="model")
        assert list(a.frame_numbers) == [0] and list(a.times) == [0.0]
        for v in range(5):
            assert _delta(a, v)[1] == pytest.approx(want.get(v, 0)), (fap_text, v)
        st = FapStream.empty(1)
        assert any(w.code == "D17" for w in decode(m, st).warnings)   # with a stream: ignored, warned
    with pytest.raises(Exception, match="lower_b_lip_lm"):
        parse("#VRML V2.0 utf8\nFace { fap FAP { raise_b_lip_lm 40 } }\n", "face.wrl", strict_bifs=True)
    with pytest.raises(ValidationError, match="D17"):
        decode(FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)])), None)


def test_d13_duplicate_key_warning_positions():
    text = (D9_TEXT % _pts_text()).replace(
        "displacements [ 0 -0.001 0 ] } ] } ]",
        "displacements [ 0 -0.001 0 ] } ] }\n      FaceDefTables { fapID 3 faceDefMesh [ FaceDefMesh {\n"
        "        faceSceneGraphNode USE Jaw intervalBorders [ 0 1000 ] coordIndex [ 1 ] displacements [ 0 1 0 ] } ] } ]")
    m = FaceModel.from_scene(parse(text, "face.wrl"))
    d13 = [w for w in m.warnings if w.code == "D13"]
    assert len(d13) == 1
    assert str(d13[0]) == "face.wrl:11:7: warning: FAP 3 (open_jaw) has 2 FaceDefTables (lines 6, 11); their effects add"
    st = FapStream.empty(1)
    st.set_fap(3, 512)
    a = decode(m, st)
    np.testing.assert_allclose(a.meshes[0].points[0, :2], [(0, 0.985, 0), (1, 1 + 15, 0)], atol=1e-5)


def test_d17_viseme_and_expression_nodes_in_the_fap_node():
    ifs = _mesh()
    tabs = [_tab(ifs, 1, 1, vertex=7, d=(0, 0.01, 0)), _tab(ifs, 1, 10, vertex=7, d=(0, -0.02, 0)),
            _tab(ifs, 2, 1, vertex=3, d=(0.002, 0.001, 0)), _tab(ifs, 2, 6, vertex=3, d=(0, 0.004, 0))]
    sc = parse("#VRML V2.0 utf8\nFace { fap FAP { viseme Viseme { viseme_select1 1 viseme_select2 10 "
               "viseme_blend 40 } expression Expression { expression_select1 1 expression_intensity1 63 "
               "expression_select2 6 expression_intensity2 20 } } }\n", "face.wrl")
    m = FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)], fap=sc.roots[0].fields["fap"]))
    a = decode(m)
    np.testing.assert_allclose(_delta(a, 7), (0, -0.06, 0), atol=1e-6)          # D5 worked example
    np.testing.assert_allclose(_delta(a, 3), (0.126, 0.143, 0), atol=1e-6)
