"""Scene parser, node-spec table, DEF/USE, PROTO, BT, writer round trips (mpeg4fa.scene)."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.errors import ParseError, UnsupportedError
from mpeg4fa.scene import (Limits, Node, Scene, expand_protos, load, nodespec, parse, proto_body, save,
                           scenes_equal, to_bifs, summary, write)
from mpeg4fa.scene.nodes import SFImage

H = "#VRML V2.0 utf8\n"

# D9's worked example scene, with 84 feature points (D1's FAPU points at their fdp_index, others at 0).
_FP = np.zeros((84, 3))
for _label, _xyz in {"3.1": (34.5, 108, 20), "3.3": (34.5, 92, 20), "3.5": (34.5, 100, 18),
                     "3.6": (-34.5, 100, 18), "9.15": (0, 49, 30), "2.2": (0, 19, 28), "8.3": (25, 18, 25),
                     "8.4": (-25, 18, 25)}.items():
    _FP[spec.fdp_index(_label)] = _xyz
D9_SCENE = H + """Face {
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
""" % ", ".join(" ".join(repr(float(v)) for v in row) for row in _FP)


def test_node_spec_table_covers_vrml97_and_face_nodes():
    vrml97 = ("Anchor Appearance AudioClip Background Billboard Box Collision Color ColorInterpolator Cone "
              "Coordinate CoordinateInterpolator Cylinder CylinderSensor DirectionalLight ElevationGrid Extrusion "
              "Fog FontStyle Group ImageTexture IndexedFaceSet IndexedLineSet Inline LOD Material MovieTexture "
              "NavigationInfo Normal NormalInterpolator OrientationInterpolator PixelTexture PlaneSensor "
              "PointLight PointSet PositionInterpolator ProximitySensor ScalarInterpolator Script Shape Sound "
              "Sphere SphereSensor SpotLight Switch Text TextureCoordinate TextureTransform TimeSensor "
              "TouchSensor Transform Viewpoint VisibilitySensor WorldInfo").split()
    assert len(vrml97) == 54 and set(vrml97) == set(nodespec.VRML97_NODES)
    for name in ("Face", "FDP", "FAP", "FIT", "FaceDefTables", "FaceDefMesh", "FaceDefTransform", "Viseme",
                 "Expression", "OrderedGroup"):
        assert name in nodespec.NODE_SPECS
    # MPEG4-FBA.md §5.2 interfaces, by name and type
    assert list(nodespec.NODE_SPECS["FDP"]) == ["featurePointsCoord", "textureCoord", "faceDefTables",
                                                "faceSceneGraph", "useOrthoTexture"]
    assert nodespec.field_type("FaceDefMesh", "displacements") == "MFVec3f"
    assert nodespec.field_type("FaceDefTransform", "rotationDef") == "SFRotation"
    assert nodespec.NODE_SPECS["FaceDefTables"]["fapID"].access == "field"
    # FAP node: viseme, expression, then FAPs 3..68 by GPAC bifs_name (D17)
    fap_fields = list(nodespec.NODE_SPECS["FAP"])
    assert fap_fields[:2] == ["viseme", "expression"] and len(fap_fields) == 68
    assert fap_fields[2:] == [spec.fap(k).bifs_name for k in range(3, 69)]
    assert fap_fields[52] == "stretch_l_cornerlip"  # field k is FAP k+1 (MPEG4-FBA.md §5.2): FAP 53


def test_defaults_from_spec():
    # D17 / MPEG4-FBA.md §5.2 defaults
    assert nodespec.default_value("FaceDefTables", "fapID") == 1
    assert nodespec.default_value("FaceDefTables", "highLevelSelect") == 1
    assert nodespec.default_value("FaceDefTransform", "fieldId") == 1
    assert np.array_equal(nodespec.default_value("FaceDefTransform", "rotationDef"), [0, 0, 1, 0])
    assert np.array_equal(nodespec.default_value("FaceDefTransform", "scaleDef"), [1, 1, 1])
    assert np.array_equal(nodespec.default_value("FaceDefTransform", "translationDef"), [0, 0, 0])
    assert nodespec.default_value("FAP", "open_jaw") is None  # +I: not transmitted
    assert nodespec.default_value("NavigationInfo", "type") == ["WALK", "ANY"]
    assert nodespec.default_value("Switch", "whichChoice") == -1
    # fresh copies
    a = nodespec.default_value("Transform", "scale")
    a[0] = 5
    assert nodespec.default_value("Transform", "scale")[0] == 1
    with pytest.raises(KeyError):
        nodespec.field_type("Transform", "nosuch")


def test_d9_example_sharing_and_values():
    s = parse(D9_SCENE, "face.wrl")
    fdp = s.roots[0]["fdp"]
    mesh = fdp["faceDefTables"][0]["faceDefMesh"][0]
    ifs = mesh["faceSceneGraphNode"]
    shape = fdp["faceSceneGraph"][0]["children"][0]
    assert shape["geometry"] is ifs  # USE is the same node (D9)
    assert s.defs["Jaw"] is ifs
    assert ifs["coord"]["point"].shape == (3, 3) and ifs["coord"]["point"].dtype == np.float64
    assert ifs["coordIndex"].dtype == np.int64 and ifs["coordIndex"].tolist() == [0, 1, 2, -1]
    assert mesh["displacements"].tolist() == [[0, -0.001, 0]]
    assert fdp["featurePointsCoord"]["point"].shape == (84, 3)
    assert fdp["featurePointsCoord"]["point"][spec.fdp_index("9.15")].tolist() == [0, 49, 30]
    t = fdp["faceDefTables"][0]
    assert t["fapID"] == 3 and not t.is_set("highLevelSelect") and t["highLevelSelect"] == 1
    # positions: the node's type token and the field's value start
    text = D9_SCENE
    off = text.index("IndexedFaceSet")
    line = text.count("\n", 0, off) + 1
    col = off - text.rfind("\n", 0, off)
    assert (ifs.pos.line, ifs.pos.col) == (line, col)
    off = text.index("[ 0 1000 ]")
    assert mesh.field_pos["intervalBorders"].line == text.count("\n", 0, off) + 1
    assert mesh.field_pos["intervalBorders"].col == off - text.rfind("\n", 0, off)
    assert len(list(s.walk())) == 11 and len(s.find("IndexedFaceSet")) == 1


def test_d17_fap_node_names_and_aliases():
    s = parse(H + "FAP { open_jaw 512 stretch_l_cornerlip 100 }")
    f = s.roots[0]
    # stretch_l_cornerlip inside a FAP node is FAP 53 (GPAC name), never FAP 6 (D17)
    assert nodespec.fap_field_number("stretch_l_cornerlip") == 53
    assert f["open_jaw"] == 512 and f["stretch_l_cornerlip"] == 100
    assert f.is_set("open_jaw") and not f.is_set("stretch_l_corner") and f["stretch_l_corner"] is None
    s = parse(H + "FAP { raise_b_lip_lm 40 raise_b_lip_rm 41 stretch_l_cornerlip_o 1 stretch_r_cornerlip_o 2 "
              "raise_l_cornerlib_o 3 }")
    f = s.roots[0]
    assert f.fields == {"lower_b_lip_lm": 40, "lower_b_lip_rm": 41, "stretch_l_cornerlip": 1,
                        "stretch_r_cornerlip": 2, "raise_l_cornerlip_o": 3}
    assert [nodespec.fap_field_number(k) for k in f.fields] == [10, 11, 53, 54, 59]
    s = parse(H + "FDP { textureCoords TextureCoordinate { point [ 0 0 ] } }")
    assert s.roots[0].is_set("textureCoord")


def test_vrml97_scene_with_common_nodes_parses():
    text = H + """
    WorldInfo { title "x" info "one" }
    NavigationInfo { type "EXAMINE" headlight FALSE avatarSize [ 0.1 1 .5 ] }
    Viewpoint { position 0 0 10 orientation 0 1 0 0.5 fieldOfView 0.8 description "v" }
    Background { skyColor [ 0 0 0.5 ] skyAngle [ ] }
    DirectionalLight { direction 0 -1 0 }
    Inline { url [ "other.wrl" ] }
    DEF SW Switch { whichChoice 0 choice [ Group { } Shape { geometry Box { size 1 2 3 } } ] }
    LOD { range [ 10, 20 ] level [ Billboard { axisOfRotation 0 1 0 } Shape { geometry Sphere { } } ] }
    DEF T TimeSensor { cycleInterval 2 loop TRUE }
    DEF OI OrientationInterpolator { key [ 0 1 ] keyValue [ 0 1 0 0, 0 1 0 3.14 ] }
    DEF X Transform { children Shape { appearance Appearance { material Material { diffuseColor 1 0 0 }
      texture PixelTexture { image 2 1 3 0xFF0000 0x00FF00 } }
      geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0 1 0 0 0 1 0 ] } coordIndex 0 } } }
    ROUTE T.fraction_changed TO OI.set_fraction
    ROUTE OI.value_changed TO X.set_rotation
    """
    s = parse(text)
    assert [r.type for r in s.roots] == ["WorldInfo", "NavigationInfo", "Viewpoint", "Background",
                                         "DirectionalLight", "Inline", "Switch", "LOD", "TimeSensor",
                                         "OrientationInterpolator", "Transform"]
    assert s.roots[0]["info"] == ["one"]
    assert s.roots[1]["type"] == ["EXAMINE"] and s.roots[1]["headlight"] is False
    assert s.roots[1]["avatarSize"].tolist() == [0.1, 1, 0.5]
    assert s.roots[9]["keyValue"].shape == (2, 4)
    img = s.roots[10]["children"][0]["appearance"]["texture"]["image"]
    assert (img.width, img.height, img.components) == (2, 1, 3) and img.pixels.tolist() == [0xFF0000, 0xFF00]
    assert s.roots[10]["children"][0]["geometry"]["coordIndex"].tolist() == [0]  # single value MF
    assert len(s.routes) == 2 and s.routes[1].to_field == "set_rotation"
    assert scenes_equal(s, parse(write(s)))


def test_proto_instances_and_expansion():
    text = H + """
    PROTO Jawed [ field SFFloat size 1  exposedField SFVec3f where 0 0 0  field MFNode kids [] ] {
      Transform { translation IS where children [ Shape { geometry Box { size 1 1 1 } } Group { children IS kids } ] }
    }
    EXTERNPROTO Ext [ field SFInt32 n ] [ "ext.wrl#Ext" ]
    DEF P Jawed { where 1 2 3 kids [ DEF K Shape { } ] }
    Jawed { }
    Ext { n 4 }
    Group { children USE K }
    """
    s = parse(text)
    inst = s.roots[0]
    assert inst.type == "Jawed" and inst.proto is s.protos["Jawed"] and inst.def_name == "P"
    assert inst["where"].tolist() == [1, 2, 3] and s.roots[1]["size"] == 1.0
    body = proto_body(inst)
    assert body.type == "Transform" and body["translation"].tolist() == [1, 2, 3]
    assert body["children"][1]["children"][0] is s.defs["K"] or body["children"][1]["children"][0].type == "Shape"
    default_body = proto_body(s.roots[1])
    assert default_body["translation"].tolist() == [0, 0, 0] and default_body["children"][1]["children"] == []
    assert s.protos["Ext"].external and s.protos["Ext"].urls == ["ext.wrl#Ext"]
    ex = expand_protos(s)
    assert [r.type for r in ex.roots] == ["Transform", "Transform", "Ext", "Group"]
    # sharing survives expansion: K in the instance and in the last Group is one node
    k1 = ex.roots[0]["children"][1]["children"][0]
    assert ex.roots[3]["children"][0] is k1 and ex.defs["K"] is k1
    assert not any(isinstance(n.proto, type(s.protos["Jawed"])) and not n.proto.external for n in ex.walk())
    assert list(ex.protos) == ["Ext"]
    ex2 = parse(write(ex))
    assert scenes_equal(ex, ex2)
    assert scenes_equal(s, parse(write(s)))


def test_script_interface_round_trip():
    text = H + 'DEF S Script { url "javascript:x" eventIn SFBool go field SFFloat k 2.5 eventOut SFInt32 n }\n'
    s = parse(text)
    node = s.roots[0]
    assert node["k"] == 2.5 and node["url"] == ["javascript:x"] and "go" in node.proto.fields
    assert scenes_equal(s, parse(write(s)))


def test_bt_scene_skips_descriptors_and_commands():
    text = """InitialObjectDescriptor { objectDescriptorID 1 esDescr [ ES_Descriptor { ES_ID 1 } ] }
OrderedGroup { children [
  DEF F Face { fdp FDP { faceSceneGraph [ Shape { geometry Box { } } ] } }
] }
AT 1000 { REPLACE F.fap BY FAP { open_jaw 5 } }
"""
    s = parse(text, "face.bt")
    assert s.format == "bt" and [r.type for r in s.roots] == ["OrderedGroup"]
    assert s.defs["F"].type == "Face"
    msgs = [d.message for d in s.diagnostics]
    assert any("InitialObjectDescriptor" in m for m in msgs) and any("AT 1000" in m for m in msgs)
    assert [d.line for d in s.diagnostics] == [1, 5]
    bt = write(s, "bt")
    assert not bt.startswith("#VRML")
    assert scenes_equal(s, parse(bt, format="bt"))


def test_format_detection_d9():
    assert parse(H + "Group {}").format == "vrml"
    assert parse("Group {}").format == "bt"
    assert parse("Group {}", format="vrml").format == "vrml"
    with pytest.raises(UnsupportedError, match="V1.0"):
        parse("#VRML V1.0 ascii\nSeparator {}")
    with pytest.raises(UnsupportedError, match="XMT"):
        parse('<?xml version="1.0"?><XMT-A/>')


def test_load_gzip_and_save(tmp_path):
    s = parse(D9_SCENE, "face.wrl")
    out = tmp_path / "face.wrl.gz"
    save(s, out)
    raw = out.read_bytes()
    assert raw[:2] == b"\x1f\x8b" and raw[4:8] == b"\0\0\0\0"  # gzip header mtime 0 (deterministic)
    save(s, tmp_path / "again.wrl.gz")
    assert (tmp_path / "again.wrl.gz").read_bytes() == raw
    back = load(out)
    assert scenes_equal(to_bifs(s), back)  # written in the BIFS-typed form (D18 rule 3)
    (tmp_path / "x").mkdir()
    save(s, tmp_path / "x" / "faithful.wrl.gz", bifs=False)
    assert scenes_equal(s, load(tmp_path / "x" / "faithful.wrl.gz"))
    # gzip detected by magic bytes, whatever the name
    (tmp_path / "plain.wrl").write_bytes(gzip.compress(D9_SCENE.encode()))
    assert scenes_equal(s, load(tmp_path / "plain.wrl"))
    save(s, tmp_path / "f.bt")
    assert load(tmp_path / "f.bt").format == "bt"
    assert (tmp_path / "f.wrl").exists() is False
    save(s, tmp_path / "f.wrl")
    assert (tmp_path / "f.wrl").read_text().startswith("#VRML V2.0 utf8\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again.wrl.gz", "f.bt", "f.wrl", "face.wrl.gz",
                                                          "plain.wrl", "x"]


def test_writer_floats_bit_exact_and_generated_defs():
    vals = np.array([0.1, 1 / 3, -0.0, 1e-300, 123456789.125, 2.0 ** 60, 5e-324])
    coord = Node("Coordinate", {"point": np.column_stack([vals, vals[::-1], vals * 7])})
    shared = Node("IndexedFaceSet", {"coord": coord, "coordIndex": np.array([0, 1, 2, -1])})
    s = Scene([Node("Group", {"children": [Node("Shape", {"geometry": shared}),
                                           Node("Shape", {"geometry": shared})]})])
    text = write(s)
    assert "DEF _N1 IndexedFaceSet" in text and "USE _N1" in text
    back = parse(text)
    assert scenes_equal(s, back, names=False) and not scenes_equal(s, back)
    p = back.roots[0]["children"][0]["geometry"]["coord"]["point"]
    assert p.tobytes() == coord["point"].tobytes()  # bit-exact, -0.0 included
    assert back.roots[0]["children"][1]["geometry"] is back.roots[0]["children"][0]["geometry"]


def test_writer_renames_clashing_def_names():
    a = Node("Shape", def_name="A")
    b = Node("Shape", {"geometry": Node("Box")}, def_name="A")
    # a is used again after b: writing b as "DEF A" would make the last USE bind to b, so b is renamed
    s = Scene([Node("Group", {"children": [a, b, a]})])
    back = parse(write(s))
    kids = back.roots[0]["children"]
    assert kids[0] is kids[2] and kids[1] is not kids[0] and kids[1]["geometry"].type == "Box"
    assert kids[0].def_name == "A" and kids[1].def_name not in (None, "A")


def test_scenes_equal_detects_differences():
    s1 = parse(D9_SCENE)
    s2 = parse(D9_SCENE.replace("0 -0.001 0", "0 -0.0010000000000000002 0"))
    assert scenes_equal(s1, parse(D9_SCENE)) and not scenes_equal(s1, s2)
    # sharing structure matters: the same values without USE are not equal
    s3 = parse(D9_SCENE.replace("geometry USE Jaw", "geometry IndexedFaceSet { coord Coordinate { point "
                                "[ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 -1 ] }"))
    assert not scenes_equal(s1, s3)


def test_summary_counts():
    s = parse(D9_SCENE, "face.wrl")
    d = summary(s)
    assert d["meshes"] == [{"def": "Jaw", "vertices": 3, "faces": 1, "position": d["meshes"][0]["position"]}]
    assert d["faces"][0]["feature_points"] == 84
    assert d["faces"][0]["tables"] == [{"fapID": 3, "highLevelSelect": None, "tables": 1, "meshes": 1,
                                        "vertices": 1, "transforms": 0}]
    assert d["transforms"]["count"] == 1 and d["defs"] == ["Jaw"]


def test_deep_nesting_no_recursion_error():
    depth = 1500  # beyond Python's recursion limit
    text = H + "Group { children [ " * depth + "] } " * depth
    s = parse(text, limits=Limits(max_depth=depth + 1))
    n, k = s.roots[0], 1
    while n["children"]:
        n, k = n["children"][0], k + 1
    assert k == depth
    again = parse(write(s), limits=Limits(max_depth=depth + 1))
    assert scenes_equal(s, again)


def test_comments_commas_crlf():
    text = H.replace("\n", "\r\n") + "Coordinate { # comment ] here\r\n point [ 1, 2, 3, # c ]\r\n 4 5 6 ] }\r\n"
    s = parse(text)
    assert s.roots[0]["point"].tolist() == [[1, 2, 3], [4, 5, 6]]


def test_sfimage_and_strings_round_trip():
    s = Scene([Node("PixelTexture", {"image": SFImage(2, 2, 1, np.array([0, 255, 17, 3]))}),
               Node("WorldInfo", {"title": 'say "hi" \\ there', "info": ["", "ü", "a\nb"]})])
    assert scenes_equal(s, parse(write(s)))


def test_writer_uses_interface_order():
    n = Node("Transform", {"translation": np.array([1.0, 2, 3]), "children": [], "center": np.zeros(3)})
    text = write(Scene([n]))
    assert text.index("center") < text.index("children") < text.index("translation")


def test_d18_ifs_face_scene_graph_node_warns_and_strict_bifs_refuses():
    text = H + "FaceDefMesh { faceSceneGraphNode IndexedFaceSet { } }"
    d = parse(text, "face.wrl").diagnostics
    assert [(x.code, x.severity, x.line, x.col) for x in d] == [("BIF001", "warning", 2, 34)]
    assert str(d[0]) == ("face.wrl:2:34: warning: IndexedFaceSet is not an SF3DNode "
                         "(FaceDefMesh.faceSceneGraphNode; write the Shape)")
    with pytest.raises(ParseError) as e:
        parse(text, "face.wrl", strict_bifs=True)
    assert str(e.value).startswith("face.wrl:2:34: IndexedFaceSet is not an SF3DNode")
    assert parse(H + "FaceDefMesh { faceSceneGraphNode Shape { } }", strict_bifs=True).diagnostics == []


def test_exporter_style_def_names():
    # names starting with a digit are not VRML97 Ids but exporters write them; '.' stays refused (ROUTE)
    s = parse(H + "DEF 3ds-Obj_01 Group { } Group { children USE 3ds-Obj_01 }")
    assert s.roots[1]["children"][0] is s.roots[0] and s.roots[0].def_name == "3ds-Obj_01"
    assert scenes_equal(s, parse(write(s)))


def test_item_where_positions_items():
    # D1: FAPU errors are positioned at the featurePointsCoord point itself
    s = parse(D9_SCENE, "face.wrl")
    coord = s.roots[0]["fdp"]["featurePointsCoord"]
    i = spec.fdp_index("3.5")
    p = coord.item_where("point", i)
    text = D9_SCENE
    off = text.index("[ ", text.index("featurePointsCoord")) + 2
    for _ in range(i):  # items are "x y z, " groups: skip i commas
        off = text.index(", ", off) + 2
    assert (p.line, p.col) == (text.count("\n", 0, off) + 1, off - text.rfind("\n", 0, off))
    assert text[off:off + 4] == "34.5"
    # multi-line layout with comments, and the fallbacks
    t2 = H + "Coordinate { point [\n  1 2 3,  # a\n  4 5 6,\n    7 8 9 ] }\nGroup { children [ Shape { } Group { } ] }"
    s2 = parse(t2)
    c = s2.roots[0]
    assert [(q.line, q.col) for q in (c.item_where("point", k) for k in range(3))] == [(3, 3), (4, 3), (5, 5)]
    assert c.item_where("point", 3) == c.where("point")
    g = s2.roots[1]
    assert g.item_where("children", 1) is g["children"][1].pos
    assert Node("Coordinate").item_where("point", 0) is None
