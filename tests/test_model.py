"""FaceModel building: scene graph walk (D9), triangulation, attributes, FAPU/feature points (D1, D12),
table compilation (D2, D5), load_model from files."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from mpeg4fa.errors import ValidationError
from mpeg4fa.model import FaceModel, load_model
from mpeg4fa.testing.faces import (D1_POINTS, face_def_mesh, face_def_tables, face_scene, feature_points_array,
                                 indexed_face_set, shape)
from mpeg4fa.scene import parse
from mpeg4fa.scene.nodes import Node

FP = feature_points_array(D1_POINTS)

TEXT = """#VRML V2.0 utf8
Face {
  fdp FDP {
    featurePointsCoord Coordinate { point [ 0 0 0, 1 1 1 ] }
    faceSceneGraph [
      DEF Head Transform {
        translation 0 1 0
        children [
          DEF SkinShape Shape {
            appearance Appearance { material Material { diffuseColor 0.9 0.7 0.6 } }
            geometry IndexedFaceSet {
              coord DEF C Coordinate { point [ 0 0 0, 1 0 0, 1 1 0, 0 1 0, 2 0 0 ] }
              coordIndex [ 0 1 2 3 -1 1 4 2 ]
              texCoord TextureCoordinate { point [ 0 0, 1 0, 1 1, 0 1, 0.5 0.5 ] }
            }
          }
          Group { children [ Transform { scale 2 2 2 children [ Shape { geometry DEF Lid IndexedFaceSet {
            coord USE C coordIndex [ 0 1 2 -1 ] ccw FALSE } } ] } ] }
        ]
      }
      Switch { whichChoice -1 choice [ Shape { geometry IndexedFaceSet { coord Coordinate { point [ 9 9 9 ] }
        coordIndex [ 0 0 0 -1 ] } } ] }
      Shape { geometry IndexedFaceSet { coordIndex [ ] } }
    ]
  }
}
"""


def test_scene_graph_walk_and_attributes():
    m = FaceModel.from_scene(parse(TEXT, "face.wrl"))
    assert [x.name for x in m.meshes] == ["SkinShape", "Lid"]
    assert len(m.coords) == 1 and m.meshes[0].coord == m.meshes[1].coord == 0      # shared Coordinate
    np.testing.assert_array_equal(m.meshes[0].faces, [[0, 1, 2], [0, 2, 3], [1, 4, 2]])   # fan, no -1 at end
    np.testing.assert_array_equal(m.meshes[1].faces, [[2, 1, 0]])                          # ccw FALSE flipped
    np.testing.assert_allclose(m.meshes[0].color, (0.9, 0.7, 0.6))
    assert m.meshes[1].color is None
    np.testing.assert_allclose(m.meshes[0].texcoords[4], (0.5, 0.5))
    assert [t.name for t in m.transforms] == ["Head", "transform1"]
    assert [t.parent for t in m.transforms] == [-1, 0]
    assert m.meshes[0].chain == (0,) and m.meshes[1].chain == (0, 1)
    np.testing.assert_array_equal(m.meshes[1].neutral[2], (1, 1, 0))   # local, before the Transforms
    n0, n1 = m.neutral_points()
    np.testing.assert_allclose(n0[2], (1, 2, 0))          # + translation (0, 1, 0)
    np.testing.assert_allclose(n1[2], (2, 3, 0))          # scale 2, then translation
    assert any("no coord" in s for s in m.skipped)
    assert m.fp_present.sum() == 2 and np.isnan(m.feature_points[2:]).all()
    assert set(m.fapu_errors) == {"IRISD0", "ES0", "ENS0", "MNS0", "MW0"}
    assert np.isnan(m.fap_units[3]) and m.fap_units[49] == 1e-5


def test_out_of_range_mesh_index_is_positioned():
    bad = TEXT.replace("coordIndex [ 0 1 2 3 -1 1 4 2 ]", "coordIndex [ 0 1 2 3 -1 1 5 2 ]")
    with pytest.raises(ValidationError) as ei:
        FaceModel.from_scene(parse(bad, "face.wrl"))
    assert ei.value.location() == "face.wrl:13:26" and "item 7 = 5 is outside 0..4" in ei.value.msg


def test_first_face_and_no_face():
    a = Node("Face", {"fdp": Node("FDP", {})}, def_name="A")
    b = Node("Face", {"fdp": Node("FDP", {})}, def_name="B")
    from mpeg4fa.scene.nodes import Scene

    sc = Scene(roots=[Node("Group", {"children": [a, b]})], defs={"A": a, "B": b})
    assert FaceModel.from_scene(sc).face is a
    assert FaceModel.from_scene(sc, face="B").face is b
    with pytest.raises(ValidationError, match="no Face"):
        FaceModel.from_scene(Scene(roots=[Node("Group", {})]))


def test_table_queries_and_reachability():
    ifs = indexed_face_set(np.zeros((4, 3)), [0, 1, 2, -1])
    other = indexed_face_set(np.zeros((4, 3)), [0, 1, 2, -1])
    t3 = face_def_tables(3, meshes=[face_def_mesh(ifs, [0, 10], [1], [(0, 1, 0)])])
    v5 = face_def_tables(1, 5, meshes=[face_def_mesh(ifs, [0, 63], [2], [(0, 1, 0)])])
    m = FaceModel.from_scene(face_scene(FP, [t3, v5], [shape(ifs)]))
    assert m.has_table(3) and m.has_table(1, 5) and not m.has_table(1, 4) and not m.has_table(4)
    assert m.table_keys() == {(3, 0), (1, 5)}
    bad = face_def_tables(3, meshes=[face_def_mesh(other, [0, 10], [1], [(0, 1, 0)])])
    with pytest.raises(ValidationError, match="not reachable"):
        FaceModel.from_scene(face_scene(FP, [bad], [shape(ifs)]))
    with pytest.raises(ValidationError, match="fapID 69 is outside 1..68"):
        FaceModel.from_scene(face_scene(FP, [face_def_tables(69)], [shape(ifs)]))


def test_load_model_from_files(tmp_path):
    p = tmp_path / "face.wrl"
    p.write_text(TEXT, encoding="utf-8")
    assert [m.name for m in load_model(p).meshes] == ["SkinShape", "Lid"]
    g = tmp_path / "face.wrl.gz"
    g.write_bytes(gzip.compress(TEXT.encode()))
    assert len(load_model(g).meshes) == 2
    m = load_model(p, fapu={"ES0": 69, "IRISD0": 16, "ENS0": 51, "MNS0": 30, "MW0": 50})
    assert m.fapu_explicit and m.fap_units[3] == 30 / 1024


def test_default_model_if_present():
    from mpeg4fa.model import default_model_path

    try:
        path = default_model_path()
    except ValidationError as exc:
        assert "default face model" in str(exc)
        return
    m = load_model(None)
    assert path.exists() and m.meshes and m.tables and not m.fapu_errors
