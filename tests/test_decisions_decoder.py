"""DECISIONS.md worked examples for the decoder core (D1–D17), with the numbers given there.

Expected values are the decision text's own numbers or computed here by hand (noted per test)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mpeg4fa import decode
from mpeg4fa.errors import ValidationError
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import (D1_POINTS, face_def_mesh, face_def_tables, face_def_transform, face_scene,
                                 feature_points_array, indexed_face_set, shape, transform)
from mpeg4fa.scene import parse

FP = feature_points_array(D1_POINTS)
MNS = 30 / 1024


def _tri(n=3, name=None):
    pts = np.zeros((n, 3))
    pts[:, 0] = np.arange(n)
    return indexed_face_set(pts, [0, 1, 2, -1], def_name=name)


def _stream(frames: int = 1, **kw) -> FapStream:
    return FapStream.empty(frames, 25.0, **kw)


# ---------------------------------------------------------------- D1
def test_d1_fapu_numbers():
    m = FaceModel.from_scene(face_scene(FP))
    assert m.fapu == {"IRISD0": 16.0, "ES0": 69.0, "ENS0": 51.0, "MNS0": 30.0, "MW0": 50.0}
    u = m.fap_units
    assert u[19] == 0.015625            # IRISD
    assert u[6] == 0.048828125          # stretch_l_cornerlip: MW
    assert u[3] == 0.029296875          # open_jaw: MNS
    assert u[63] == 0.0498046875        # raise_nose: ENS
    assert u[49] == 1e-5                # AU
    assert u[1] == u[2] == 1.0          # FAP 1/2 (D5)
    assert 512 * u[3] == 15.0 and 1024 * u[19] == 16.0


def _fp_text(points: np.ndarray) -> str:
    return ", ".join(" ".join(f"{v:g}" for v in p) for p in points)


def test_d1_es0_error_message_and_position():
    pts = FP.copy()
    pts[18], pts[19] = (-34.5, 100, 18), (34.5, 100, 18)  # +x to the face's right
    head = "#VRML V2.0 utf8\nFace {\n  fdp FDP {\n    featurePointsCoord Coordinate {\n      point "
    text = head + "[ " + _fp_text(pts) + " ]\n    }\n" + """    faceDefTables [ FaceDefTables { fapID 37
      faceDefMesh FaceDefMesh { faceSceneGraphNode USE M intervalBorders [ 0 10 ] coordIndex [ 0 ]
        displacements [ 1 0 0 ] } } ]
    faceSceneGraph [ Shape { geometry DEF M IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] }
      coordIndex [ 0 1 2 -1 ] } } ]
  }
}
"""
    # FDP's field order puts faceDefTables first: DEF the mesh there, USE it in faceSceneGraph (D9)
    text = text.replace("faceSceneGraphNode USE M", "faceSceneGraphNode DEF M IndexedFaceSet { coord Coordinate "
                        "{ point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 -1 ] }")
    text = text.replace("geometry DEF M IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
                        "      coordIndex [ 0 1 2 -1 ] }", "geometry USE M")
    model = FaceModel.from_scene(parse(text, "face.wrl"))   # building does not need the FAPU yet
    # D1: positioned at the featurePointsCoord point of the first point named (3.5, fdp_index 18): the column of
    # its x in the one-line point list, i.e. after "[ " and the 18 points written before it with ", "
    line = 5
    col = len("      point [ ") + len(_fp_text(pts[:18])) + len(", ") + 1
    st = _stream()
    st.set_fap(37, 10)   # squeeze_l_eyebrow: ES units
    with pytest.raises(ValidationError) as ei:
        decode(model, st)
    e = ei.value
    assert e.location() == f"face.wrl:{line}:{col}"
    assert e.msg == ("ES0 = 3.5.x \u2212 3.6.x = \u221269 is not positive (feature points 3.5 [fdp_index 18] and "
                     "3.6 [fdp_index 19]); +x must point to the face's left (MPEG4-FBA.md §4.2)")
    # explicit FAPU (D1 option) or model units avoid the error
    m2 = FaceModel.from_scene(parse(text, "face.wrl"), fapu={"ES0": 69, "IRISD0": 16, "ENS0": 51, "MNS0": 30,
                                                               "MW0": 50})
    assert decode(m2, st).meshes[0].points[0, 0, 0] == pytest.approx(10 * 69 / 1024)
    assert decode(model, st, table_units="model").meshes[0].points[0, 0, 0] == pytest.approx(10.0)


@pytest.mark.parametrize("bad", [{"ES0": 0, "IRISD0": 16, "ENS0": 51, "MNS0": 30, "MW0": 50},
                                 {"ES0": math.inf, "IRISD0": 16, "ENS0": 51, "MNS0": 30, "MW0": 50},
                                 {"IRISD0": 16, "ENS0": 51, "MNS0": 30, "MW0": 50}])
def test_d1_explicit_fapu_must_be_finite_positive_and_complete(bad):
    with pytest.raises(ValidationError):
        FaceModel.from_scene(face_scene(FP), fapu=bad)


# ---------------------------------------------------------------- D2
def _d2_model(borders=(-100, 0, 50, 200), ci=(10, 11), n_disp=6, n_points=4000, order="vertex"):
    ifs = indexed_face_set(np.zeros((n_points, 3)), [0, 1, 2, -1])
    disp = np.arange(n_disp * 3, dtype=float).reshape(-1, 3)
    t = face_def_tables(4, meshes=[face_def_mesh(ifs, borders, ci, disp)])
    return FaceModel.from_scene(face_scene(FP, [t], [shape(ifs)]), displacement_order=order)


def test_d2_vertex_major_layout():
    m = _d2_model()
    ct = m.targets[0]
    assert list(ct.interval) == [0, 1, 2]
    d = np.arange(18, dtype=float).reshape(6, 3)
    for j in range(3):  # vectors 0,1,2: vertex 10 on intervals 0,1,2; 3,4,5: vertex 11
        assert list(ct.indices[j]) == [10, 11]
        np.testing.assert_array_equal(ct.disp[j], [d[j], d[3 + j]])
    assert (list(ct.lo), list(ct.hi)) == ([-100, 0, 50], [0, 50, 200])


def test_d2_interval_major_option():
    ct = _d2_model(order="interval").targets[0]
    d = np.arange(18, dtype=float).reshape(6, 3)
    for j in range(3):  # vector for vertex k, interval j = displacements[j*K + k]
        np.testing.assert_array_equal(ct.disp[j], [d[2 * j], d[2 * j + 1]])


@pytest.mark.parametrize("kw,msg", [
    (dict(borders=(0, 50, 50)), "intervalBorders must be strictly increasing (item 3: 50 after 50)"),
    (dict(borders=(10, 50, 90), n_disp=4), "intervalBorders must contain exactly one 0 (found none)"),
    (dict(n_disp=5), "displacements has 5 vectors; expected K\u00d7(N\u22121) = 2\u00d73 = 6"),
    (dict(ci=(10, 10)), "coordIndex item 2 repeats vertex 10"),
    (dict(ci=(5000,), n_disp=3), "coordIndex item 1 = 5000 is outside 0..3999"),
])
def test_d2_errors(kw, msg):
    with pytest.raises(ValidationError) as ei:
        _d2_model(**kw)
    assert ei.value.msg.startswith(msg)


def test_d2_error_is_positioned_at_the_field():
    text = """#VRML V2.0 utf8
Face { fdp FDP {
  faceDefTables [ FaceDefTables { fapID 3 faceDefMesh [ FaceDefMesh {
    faceSceneGraphNode DEF J IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 -1 ] }
    intervalBorders [ 0 1000 ] coordIndex [ 0 1 ]
    displacements [ 0 1 0 ] } ] } ]
  faceSceneGraph [ Shape { geometry USE J } ] } }
"""
    with pytest.raises(ValidationError) as ei:
        FaceModel.from_scene(parse(text, "face.wrl"))
    assert ei.value.location() == "face.wrl:6:19"
    assert "expected K\u00d7(N\u22121) = 2\u00d71 = 2" in ei.value.msg


# ---------------------------------------------------------------- D3
A, B, C = (0, 0.01, 0), (0, -0.02, 0), (0, -0.01, 0.005)


def _d3_model(fap=4, borders=(-100, 0, 50, 200), disp=(A, B, C), extra=()):
    ifs = indexed_face_set(np.zeros((3, 3)), [0, 1, 2, -1])
    tabs = [face_def_tables(fap, meshes=[face_def_mesh(ifs, borders, [0], disp)])]
    for f, b, d in extra:
        tabs.append(face_def_tables(f, meshes=[face_def_mesh(ifs, b, [0], d)]))
    return FaceModel.from_scene(face_scene(FP, tabs, [shape(ifs)]))


@pytest.mark.parametrize("p,beyond,sigma,delta", [
    (120, "extrapolate", (0, -1.7, 0.35), (0, -0.0498046875, 0.01025390625)),
    (120, "clamp", (0, -1.7, 0.35), (0, -0.0498046875, 0.01025390625)),
    (-40, "extrapolate", (0, -0.4, 0), (0, -0.01171875, 0)),
    (-40, "clamp", (0, -0.4, 0), (0, -0.01171875, 0)),
    (300, "extrapolate", (0, -3.5, 1.25), (0, -0.1025390625, 0.03662109375)),
    (300, "clamp", (0, -2.5, 0.75), (0, -0.0732421875, 0.02197265625)),
    (-150, "extrapolate", (0, -1.5, 0), (0, -0.0439453125, 0)),
    (-150, "clamp", (0, -1, 0), (0, -0.029296875, 0)),
    (25, "extrapolate", (0, -0.5, 0), (0, -0.0146484375, 0)),
    (25, "clamp", (0, -0.5, 0), (0, -0.0146484375, 0)),
    (0, "extrapolate", (0, 0, 0), (0, 0, 0)),
])
def test_d3_table(p, beyond, sigma, delta):
    m = _d3_model()
    st = _stream()
    st.set_fap(4, p)
    got = decode(m, st, beyond=beyond).meshes[0].points[0, 0]
    np.testing.assert_allclose(got, delta, atol=1e-7)
    np.testing.assert_allclose(np.asarray(sigma) * MNS, delta, atol=1e-12)  # the table's two columns agree
    got_model = decode(m, st, beyond=beyond, table_units="model").meshes[0].points[0, 0]
    np.testing.assert_allclose(got_model, sigma, atol=1e-6)


def test_d3_one_sided_and_adding():
    m = _d3_model(borders=(0, 100), disp=[(0, 1, 0)])
    st = _stream()
    st.set_fap(4, -20)
    np.testing.assert_allclose(decode(m, st).meshes[0].points[0, 0], (0, -20 * MNS, 0), atol=1e-7)
    np.testing.assert_allclose(decode(m, st, beyond="clamp").meshes[0].points[0, 0], (0, 0, 0), atol=0)
    # a FAP 5 table moving the same vertex by (0, 0.01, 0): P = 0.01 / (MNS * 0.001)
    m2 = _d3_model(extra=[(5, (0, 1000), [(0, 0.001, 0)])])
    st2 = _stream()
    st2.set_fap(4, 120)
    st2.set_fap(5, 0.01 / (MNS * 0.001))
    np.testing.assert_allclose(decode(m2, st2).meshes[0].points[0, 0],
                               np.add((0, -0.0498046875, 0.01025390625), (0, 0.01, 0)), atol=1e-6)


# ---------------------------------------------------------------- D4
def _d4_model(entries, neutral_translation=(0, 0, 0)):
    """entries: list of (fap, FaceDefTransform kwargs), in document order, on one Transform."""
    ifs = indexed_face_set([[0, 0, 10], [1, 0, 10], [0, 1, 10]], [0, 1, 2, -1])
    tr = transform([shape(ifs)], def_name="Head", center=(0, -10, 0), rotation=(0, 0, 1, 0),
                   translation=neutral_translation)
    tabs = [face_def_tables(f, transforms=[face_def_transform(tr, **kw)]) for f, kw in entries]
    return FaceModel.from_scene(face_scene(FP, tabs, [tr]))


def _frame(m, faps, **opts):
    st = _stream()
    for f, v in faps.items():
        st.set_fap(f, v)
    return decode(m, st, **opts)


def test_d4_example1_yaw():
    m = _d4_model([(49, dict(rotation=(0, 1, 0, 1)))])
    a = _frame(m, {49: 10000})
    np.testing.assert_allclose(a.meshes[0].points[0, 0], (0.998334, 0, 9.950042), atol=1e-6)
    np.testing.assert_allclose(a.transforms[0].rotation[0], (0, math.sin(0.05), 0, math.cos(0.05)), atol=1e-12)


def test_d4_example2_composition_order_is_by_fap_id():
    # FAP 49's table comes first in the document; the order must still be R_48 · R_49
    m = _d4_model([(49, dict(rotation=(0, 1, 0, 1))), (48, dict(rotation=(1, 0, 0, 1)))])
    got = _frame(m, {48: 10000, 49: 10000}).meshes[0].points[0, 0]
    np.testing.assert_allclose(got, (0.998334, -1.043305, 10.898667), atol=1e-6)
    assert not np.allclose(got, (1.093014, -1.048293, 10.893680), atol=1e-4)  # R_49 · R_48 (wrong order)


def test_d4_example3_translation():
    m = _d4_model([(3, dict(field_id=3, translation=(0, -0.1, 0.02)))], neutral_translation=(0, -4, 1))
    a = _frame(m, {3: 512})
    np.testing.assert_allclose(a.transforms[0].translation[0], (0, -5.5, 1.3), atol=1e-12)
    np.testing.assert_allclose(a.meshes[0].points[0, 0], (0, -5.5, 11.3), atol=1e-6)


@pytest.mark.parametrize("p,scale", [(128, (1.2, 1.2, 1)), (-128, (0.8, 0.8, 1))])
def test_d4_example4_scale(p, scale):
    m = _d4_model([(29, dict(field_id=2, scale=(1.1, 1.1, 1)))])
    a = _frame(m, {29: p})
    np.testing.assert_allclose(a.transforms[0].scale[0], scale, atol=1e-12)
    # the point (1, 0, 10) about center (0, -10, 0): x scaled, y offset 10 scaled
    np.testing.assert_allclose(a.meshes[0].points[0, 1], (scale[0], -10 + 10 * scale[1], 10), atol=1e-5)


def test_d4_example5_transform_units():
    m = _d4_model([(49, dict(rotation=(0, 1, 0, 0.00001)))])
    np.testing.assert_allclose(_frame(m, {49: 10000}, transform_units="model").meshes[0].points[0, 0],
                               (0.998334, 0, 9.950042), atol=1e-6)
    m1 = _d4_model([(49, dict(rotation=(0, 1, 0, 1)))])
    np.testing.assert_allclose(_frame(m1, {49: 10000}, table_units="model").meshes[0].points[0, 0],
                               (0.998334, 0, 9.950042), atol=1e-6)


def test_d4_field_id_default_and_errors():
    ifs = indexed_face_set(np.zeros((3, 3)), [0, 1, 2, -1])
    tr = transform([shape(ifs)])
    for kw, msg in ((dict(field_id=4), "fieldId 4"), (dict(rotation=(0, 0, 0, 1)), "zero axis")):
        t = face_def_tables(49, transforms=[face_def_transform(tr, **kw)])
        with pytest.raises(ValidationError, match=msg):
            FaceModel.from_scene(face_scene(FP, [t], [tr]))
    t = face_def_tables(49, transforms=[face_def_transform(ifs)])
    with pytest.raises(ValidationError, match="must be a Transform"):
        FaceModel.from_scene(face_scene(FP, [t], [tr]))
    m = FaceModel.from_scene(face_scene(FP, [face_def_tables(49, transforms=[face_def_transform(tr)])], [tr]))
    assert m.ops[0].kind == "rotation"   # fieldId defaults to 1


def test_d4_scale_warning():
    m = _d4_model([(29, dict(field_id=2, scale=(2, 1, 1)))])
    a = _frame(m, {29: -1024})   # a = -16: factor 1 - 16 = -15
    assert a.transforms[0].scale[0, 0] == pytest.approx(-15)
    assert any(w.code == "D4" and "FAP 29" in w.message and "frame 0" in w.message for w in a.warnings)
