"""BIFS node data types (D18, issue #28) and node types enforced inline, by USE and through PROTO IS (issue #29).

Expected facts come from GPAC's ``include/gpac/internal/bifs_tables.h`` (the NDT member lists of BIFS v1, in code
order) and MPEG4-FBA.md §5.1 (node codes); decoded numbers from DECISIONS.md worked examples (D9, D18)."""

from __future__ import annotations

import gzip
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mpeg4fa.errors import Mpeg4faError, ParseError, ValidationError
from mpeg4fa.model import FaceModel
from mpeg4fa.scene import Node, Scene, load, ndt, nodespec, parse, save, scenes_equal, summary, to_bifs, write

CLI = str(Path(sys.executable).with_name("mpeg4fa"))
H = "#VRML V2.0 utf8\n"

# --- facts: BIFS v1 NDT members in code order (GPAC bifs_tables.h, NDT BIFS Version 1) -------------------------
GPAC_V1 = {
    "SFWorldNode": (7, "Anchor AnimationStream Appearance AudioBuffer AudioClip AudioDelay AudioFX AudioMix "
                       "AudioSource AudioSwitch Background Background2D Billboard Bitmap Box Circle Collision Color "
                       "ColorInterpolator CompositeTexture2D CompositeTexture3D Conditional Cone Coordinate "
                       "Coordinate2D CoordinateInterpolator CoordinateInterpolator2D Curve2D Cylinder CylinderSensor "
                       "DirectionalLight DiscSensor ElevationGrid Expression Extrusion Face FaceDefMesh FaceDefTables "
                       "FaceDefTransform FAP FDP FIT Fog FontStyle Form Group ImageTexture IndexedFaceSet "
                       "IndexedFaceSet2D IndexedLineSet IndexedLineSet2D Inline LOD Layer2D Layer3D Layout "
                       "LineProperties ListeningPoint Material Material2D MovieTexture NavigationInfo Normal "
                       "NormalInterpolator OrderedGroup OrientationInterpolator PixelTexture PlaneSensor "
                       "PlaneSensor2D PointLight PointSet PointSet2D PositionInterpolator PositionInterpolator2D "
                       "ProximitySensor2D ProximitySensor QuantizationParameter Rectangle ScalarInterpolator Script "
                       "Shape Sound Sound2D Sphere SphereSensor SpotLight Switch TermCap Text TextureCoordinate "
                       "TextureTransform TimeSensor TouchSensor Transform Transform2D Valuator Viewpoint "
                       "VisibilitySensor Viseme WorldInfo"),
    "SF3DNode": (6, "Anchor AnimationStream Background Background2D Billboard Collision ColorInterpolator "
                    "Conditional CoordinateInterpolator CoordinateInterpolator2D CylinderSensor DirectionalLight "
                    "DiscSensor Face Fog Form Group Inline LOD Layer2D Layer3D Layout ListeningPoint NavigationInfo "
                    "NormalInterpolator OrderedGroup OrientationInterpolator PlaneSensor PlaneSensor2D PointLight "
                    "PositionInterpolator PositionInterpolator2D ProximitySensor2D ProximitySensor "
                    "QuantizationParameter ScalarInterpolator Script Shape Sound Sound2D SphereSensor SpotLight "
                    "Switch TermCap TimeSensor TouchSensor Transform Transform2D Valuator Viewpoint "
                    "VisibilitySensor WorldInfo"),
    "SF2DNode": (5, "Anchor AnimationStream Background2D ColorInterpolator Conditional CoordinateInterpolator2D "
                    "DiscSensor Face Form Group Inline LOD Layer2D Layer3D Layout OrderedGroup PlaneSensor2D "
                    "PositionInterpolator2D ProximitySensor2D QuantizationParameter ScalarInterpolator Script Shape "
                    "Sound2D Switch TermCap TimeSensor TouchSensor Transform2D Valuator WorldInfo"),
    "SFStreamingNode": (3, "AnimationStream AudioClip AudioSource Inline MovieTexture"),
    "SFAppearanceNode": (1, "Appearance"),
    "SFAudioNode": (3, "AudioBuffer AudioClip AudioDelay AudioFX AudioMix AudioSource AudioSwitch"),
    "SFBackground3DNode": (1, "Background"),
    "SFGeometryNode": (5, "Bitmap Box Circle Cone Curve2D Cylinder ElevationGrid Extrusion IndexedFaceSet "
                          "IndexedFaceSet2D IndexedLineSet IndexedLineSet2D PointSet PointSet2D Rectangle Sphere "
                          "Text"),
    "SFColorNode": (1, "Color"),
    "SFTextureNode": (3, "CompositeTexture2D CompositeTexture3D ImageTexture MovieTexture PixelTexture"),
    "SFCoordinateNode": (1, "Coordinate"),
    "SFExpressionNode": (1, "Expression"),
    "SFFaceDefMeshNode": (1, "FaceDefMesh"),
    "SFFaceDefTablesNode": (1, "FaceDefTables"),
    "SFFaceDefTransformNode": (1, "FaceDefTransform"),
    "SFFAPNode": (1, "FAP"),
    "SFFDPNode": (1, "FDP"),
    "SFFITNode": (1, "FIT"),
    "SFFogNode": (1, "Fog"),
    "SFFontStyleNode": (1, "FontStyle"),
    "SFTopNode": (3, "Group Layer2D Layer3D OrderedGroup"),
    "SFMaterialNode": (2, "Material Material2D"),
    "SFNavigationInfoNode": (1, "NavigationInfo"),
    "SFNormalNode": (1, "Normal"),
    "SFTextureCoordinateNode": (1, "TextureCoordinate"),
    "SFTextureTransformNode": (1, "TextureTransform"),
    "SFViewpointNode": (1, "Viewpoint"),
    "SFVisemeNode": (1, "Viseme"),
}

# --- facts: the NDT of node fields (GPAC's node table; VRML97 semantics; MPEG4-FBA.md §5.2-§5.3) -------------
GROUPING = ("Anchor", "Billboard", "Collision", "Group", "OrderedGroup", "Transform")
FIELD_FACTS = {
    **{(g, f): "SF3DNode" for g in GROUPING for f in ("addChildren", "removeChildren", "children")},
    ("Collision", "proxy"): "SF3DNode", ("LOD", "level"): "SF3DNode", ("Switch", "choice"): "SF3DNode",
    ("Appearance", "material"): "SFMaterialNode", ("Appearance", "texture"): "SFTextureNode",
    ("Appearance", "textureTransform"): "SFTextureTransformNode",
    ("Shape", "appearance"): "SFAppearanceNode", ("Shape", "geometry"): "SFGeometryNode",
    **{(n, "color"): "SFColorNode" for n in ("ElevationGrid", "IndexedFaceSet", "IndexedLineSet", "PointSet")},
    **{(n, "coord"): "SFCoordinateNode" for n in ("IndexedFaceSet", "IndexedLineSet", "PointSet")},
    **{(n, "normal"): "SFNormalNode" for n in ("ElevationGrid", "IndexedFaceSet")},
    **{(n, "texCoord"): "SFTextureCoordinateNode" for n in ("ElevationGrid", "IndexedFaceSet")},
    ("Sound", "source"): "SFAudioNode", ("Text", "fontStyle"): "SFFontStyleNode",
    ("Face", "fap"): "SFFAPNode", ("Face", "fdp"): "SFFDPNode", ("Face", "fit"): "SFFITNode",
    ("Face", "ttsSource"): "SFAudioNode", ("Face", "renderedFace"): "SF3DNode",
    ("FDP", "featurePointsCoord"): "SFCoordinateNode", ("FDP", "textureCoord"): "SFTextureCoordinateNode",
    ("FDP", "faceDefTables"): "SFFaceDefTablesNode", ("FDP", "faceSceneGraph"): "SF3DNode",
    ("FaceDefTables", "faceDefMesh"): "SFFaceDefMeshNode",
    ("FaceDefTables", "faceDefTransform"): "SFFaceDefTransformNode",
    ("FaceDefMesh", "faceSceneGraphNode"): "SF3DNode", ("FaceDefTransform", "faceSceneGraphNode"): "SF3DNode",
    ("FAP", "viseme"): "SFVisemeNode", ("FAP", "expression"): "SFExpressionNode",
}


def test_ndt_membership_and_codes_match_gpac_for_every_known_node():
    known = set(nodespec.NODE_SPECS)
    want: dict[str, dict[str, int]] = {}
    for name, (bits, members) in GPAC_V1.items():
        listed = members.split()
        assert len(listed) < 2 ** bits  # code 0 is reserved
        for code, node in enumerate(listed, 1):
            if node in known:
                want.setdefault(node, {})[name] = code
        if any(n in known for n in listed):
            assert ndt.ndt_bits()[name] == bits
    assert ndt.node_codes() == want
    assert set(want) == known  # every node mpeg4fa knows is a BIFS v1 node
    # MPEG4-FBA.md §5.1
    for node, ndt_name, code in [("Appearance", "SFWorldNode", 3), ("Coordinate", "SFWorldNode", 24),
                                 ("Face", "SF3DNode", 14), ("Face", "SF2DNode", 8), ("Group", "SF3DNode", 17),
                                 ("Group", "SFTopNode", 1), ("ImageTexture", "SFTextureNode", 3),
                                 ("IndexedFaceSet", "SFGeometryNode", 9), ("Shape", "SF3DNode", 38),
                                 ("Shape", "SF2DNode", 23), ("Transform", "SF3DNode", 47),
                                 ("Viseme", "SFWorldNode", 99), ("FaceDefMesh", "SFWorldNode", 37)]:
        assert ndt.node_codes()[node][ndt_name] == code
    assert ndt.ndts_of("IndexedFaceSet") == {"SFWorldNode", "SFGeometryNode"}
    assert "SF3DNode" not in ndt.ndts_of("IndexedFaceSet") and "SFTopNode" not in ndt.ndts_of("Face")


def test_every_node_field_has_its_ndt():
    node_fields = {(n, f.name) for n, fs in nodespec.NODE_SPECS.items() for f in fs.values()
                   if f.type in ("SFNode", "MFNode") and n != "Script"}
    assert set(ndt.field_ndts()) == node_fields
    assert ndt.field_ndts() == FIELD_FACTS
    # the face nodes' NDTs agree with the node-spec table's own (MPEG4-FBA.md §5.2)
    for (n, f), t in ndt.field_ndts().items():
        spec = nodespec.NODE_SPECS[n][f]
        if spec.ndt is not None:
            assert spec.ndt in (t, ndt.mf(t)), (n, f)


# --- D18 worked example, both forms --------------------------------------------------------------------------
def d18_scene(form: str) -> str:
    """D18's worked example in form (a) (USE Skin) or (b) (USE SkinShape); D9's numbers."""
    target = "USE Skin" if form == "a" else "USE SkinShape"
    fp = _fp()
    return H + f"""Face {{ fdp FDP {{
  featurePointsCoord Coordinate {{ point [ {fp} ] }}
  faceSceneGraph [ Transform {{ translation 0 1 0 children [
    DEF SkinShape Shape {{ geometry DEF Skin IndexedFaceSet {{
      coord Coordinate {{ point [ 0 0 0, 1 0 0, 0 1 0 ] }} coordIndex [ 0 1 2 -1 ] }} }} ] }} ]
  faceDefTables [ FaceDefTables {{ fapID 3 faceDefMesh [ FaceDefMesh {{
    faceSceneGraphNode {target}
    intervalBorders [ 0 1000 ] coordIndex [ 0 ] displacements [ 0 -0.001 0 ] }} ] }} ]
}} }}
"""


def test_d18_worked_example_both_forms_decode_identically():
    a = parse(d18_scene("a"), "face.wrl")
    b = parse(d18_scene("b"), "face.wrl")
    assert [(d.code, d.line, d.col) for d in a.diagnostics] == [("BIF001", 8, 24)]
    assert str(a.diagnostics[0]) == ("face.wrl:8:24: warning: IndexedFaceSet is not an SF3DNode "
                                     "(FaceDefMesh.faceSceneGraphNode; write the Shape)")
    assert b.diagnostics == []
    for P in (512, -300, 2000):
        pa = FaceModel.from_scene(a).deform({3: P})
        pb = FaceModel.from_scene(b).deform({3: P})
        assert np.array_equal(pa[0], pb[0])
    # D9: MNS = 30/1024, P = 512 -> vertex 0 at (0, 0.985, 0)
    assert FaceModel.from_scene(b).deform({3: 512})[0][0] == pytest.approx([0, 0.985, 0], abs=1e-6)
    with pytest.raises(ParseError) as e:
        parse(d18_scene("a"), "face.wrl", strict_bifs=True)
    assert str(e.value).splitlines()[0] == ("face.wrl:8:24: IndexedFaceSet is not an SF3DNode "
                                            "(FaceDefMesh.faceSceneGraphNode; write the Shape)")
    parse(d18_scene("b"), "face.wrl", strict_bifs=True)


@pytest.mark.parametrize("geometry,msg", [
    ("geometry Box { }", "a Shape with a Box geometry"),
    ("", "a Shape with no geometry"),
    ("geometry IndexedFaceSet { }", "a Shape whose IndexedFaceSet has no coord"),
])
def test_d18_shape_without_an_ifs_is_an_error_at_the_field(geometry, msg):
    text = d18_scene("b").replace("faceSceneGraphNode USE SkinShape", f"faceSceneGraphNode Shape {{ {geometry} }}")
    with pytest.raises(ValidationError, match=msg) as e:
        FaceModel.from_scene(parse(text, "face.wrl"))
    assert (e.value.lineno, e.value.colno) == (8, 24)
    from mpeg4fa.validate import validate

    f = [x for x in validate(parse(text, "face.wrl"), motion=False) if x.code == "TAB007"]
    assert f and (f[0].line, f[0].col) == (8, 24)


def _ifs_form(scene: Scene) -> Scene:
    """Form (a) of a Shape-form scene, by hand: every FaceDefMesh target Shape replaced by its geometry."""
    out = to_bifs(scene)  # a copy (already typed: unchanged)
    for n in out.walk():
        if n.type == "FaceDefMesh" and n.get("faceSceneGraphNode").type == "Shape":
            n.fields["faceSceneGraphNode"] = n.get("faceSceneGraphNode").get("geometry")
    return out


def test_default_model_is_bifs_typed_and_decodes_as_its_ifs_form():
    from mpeg4fa.model import default_model_path

    sc = load(default_model_path(), strict_bifs=True)
    assert sc.diagnostics == []
    targets = [n.get("faceSceneGraphNode") for n in sc.find("FaceDefMesh")]
    assert targets and all(t.type == "Shape" for t in targets)
    a, b = FaceModel.from_scene(sc), FaceModel.from_scene(_ifs_form(sc))
    assert [m.name for m in a.meshes] == [m.name for m in b.meshes]
    rng = np.random.default_rng(7)
    for _ in range(3):
        vals = {f: float(rng.integers(-500, 500)) for f in range(3, 69)}
        vals["viseme"] = (int(rng.integers(1, 15)), int(rng.integers(1, 15)), 30)
        vals["expression"] = (int(rng.integers(1, 7)), 40, int(rng.integers(1, 7)), 20)
        for x, y in zip(a.deform(vals), b.deform(vals)):
            assert np.array_equal(x, y)


def test_worked_examples_in_both_forms_decode_identically():
    """Every conformance case whose title is a decision's worked example: the scene as written (IndexedFaceSet
    form) and its BIFS-typed form (to_bifs, read back) decode to the same points."""
    pytest.importorskip("conformance")
    from conformance.build import Case
    from conformance.cases import all_cases
    from conformance.emit import scene_text

    done = 0
    for c in all_cases():
        if not isinstance(c, Case) or "worked example" not in c.title or c.name.startswith("d18_"):
            continue
        a = parse(scene_text(c.scene), "a.wrl")
        b = parse(write(a, "vrml"), "b.wrl", strict_bifs=True)
        assert not b.diagnostics, c.name
        ma, mb = FaceModel.from_scene(a), FaceModel.from_scene(b)
        for rec in (c.stream.records if c.stream else [])[:4]:
            vals = {f: v for f, v in rec.low.items()}
            if rec.vis:
                vals["viseme"] = rec.vis[:3]
            if rec.expr:
                vals["expression"] = rec.expr[:4]
            for x, y in zip(ma.deform(vals), mb.deform(vals)):
                assert np.array_equal(x, y), c.name
        done += 1
    assert done >= 15


# --- node types on every field: inline, USE, IS (issue #29) ---------------------------------------------------
FACE = ("Face {{ fdp FDP {{ featurePointsCoord Coordinate {{ point [ 0 0 0 ] }} faceSceneGraph [ Shape {{ geometry "
        "IndexedFaceSet {{ coord {coord} texCoord {tex} coordIndex [ 0 1 2 -1 ] }} }} ] }} }}")
COORD = "Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] }"
TEX = "TextureCoordinate { point [ 0 0, 1 0, 0 1 ] }"


@pytest.mark.parametrize("text,needle", [
    # inline: TextureCoordinate as coord (2 or 6 values: never read as 3-D points)
    (H + FACE.format(coord="TextureCoordinate { point [ 0 0 ] }", tex="NULL"), "TextureCoordinate { point [ 0 0 ]"),
    (H + FACE.format(coord=TEX, tex="NULL"), TEX),
    # by USE
    (H + f"DEF T {TEX}\n" + FACE.format(coord="USE T", tex="NULL"), "USE T"),
    # through IS: a Coordinate as texCoord, a TextureCoordinate as featurePointsCoord
    (H + "PROTO M [ field SFNode t NULL ] { IndexedFaceSet { coord Coordinate { point [ 0 0 0 ] } texCoord IS t } }\n"
     "Face { fdp FDP { faceSceneGraph [ Shape { geometry M { t " + COORD + " } } ] } }",
     "Coordinate { point [ 0 0 0, "),
    (H + "PROTO P [ field SFNode c NULL ] { FDP { featurePointsCoord IS c } }\n"
     "Face { fdp P { c " + TEX + " } }", TEX),
    # an IS default that reaches the wrong field (issue #29's KeyError reproducer)
    (H + "PROTO T [ field MFNode m [ Group { } ] ] { FaceDefTables { fapID 3 faceDefMesh IS m } }\n"
     "Face { fdp FDP { faceDefTables [ T { } ] } }", "Group { }"),
    (H + "PROTO T [ field MFNode m [ ] ] { FaceDefTables { fapID 3 faceDefMesh IS m } }\n"
     "Face { fdp FDP { faceDefTables [ T { m [ Transform { } ] } ] } }", "Transform { }"),
    # nested PROTOs: the outer field reaches FaceDefMesh.faceSceneGraphNode... through the inner one
    (H + "PROTO In [ field SFNode g NULL ] { Shape { geometry IS g } }\n"
     "PROTO Out [ field SFNode h NULL ] { Transform { children [ In { g IS h } ] } }\n"
     "Out { h Transform { } }", "Transform { } }"),
])
def test_wrong_node_type_is_a_positioned_parse_error(text, needle, tmp_path):
    with pytest.raises(ParseError) as e:
        parse(text, "face.wrl")
    line = text[:text.index(needle)].count("\n") + 1
    col = text.index(needle) - (text.rfind("\n", 0, text.index(needle)) + 1) + 1
    assert (e.value.lineno, e.value.colno) == (line, col), str(e.value)
    p = tmp_path / "face.wrl"
    p.write_text(text, encoding="utf-8")
    for args in (["info", str(p)], ["validate", str(p)], ["decode", "-m", str(p), "-o", str(tmp_path / "o.npz")]):
        r = subprocess.run([CLI, *args], capture_output=True, text=True)
        assert r.returncode == 2 and "Traceback" not in r.stderr, (args, r.stderr)
        if args[0] != "validate":
            assert r.stderr.startswith(f"{p}:{line}:{col}: error: "), r.stderr
    assert not (tmp_path / "o.npz").exists()


FDP_BODY = ("featurePointsCoord Coordinate { point [ %s ] } faceSceneGraph [ DEF S Shape { geometry DEF Skin "
            "IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 -1 ] } } ] "
            "faceDefTables [ %s ]")
TABLE = ("FaceDefTables { fapID 3 faceDefMesh [ FaceDefMesh { faceSceneGraphNode USE S intervalBorders [ 0 1000 ] "
         "coordIndex [ 0 ] displacements [ 0 -0.001 0 ] } ] }")


D1_POINTS = {1: (0, 19, 28), 14: (34.5, 108, 20), 16: (34.5, 92, 20), 18: (34.5, 100, 18), 19: (-34.5, 100, 18),
             45: (25, 18, 25), 46: (-25, 18, 25), 67: (0, 49, 30)}  # D1's FAPU points at their fdp_index


def _fp() -> str:
    pts = np.zeros((84, 3))
    for i, p in D1_POINTS.items():
        pts[i] = p
    return ", ".join(" ".join(f"{v:g}" for v in p) for p in pts)


@pytest.mark.parametrize("text", [
    H + "PROTO MyFDP [ ] { FDP { " + FDP_BODY % (_fp(), TABLE) + " } }\nFace { fdp MyFDP { } }",
    H + "PROTO MyFace [ field SFNode d NULL ] { Face { fdp IS d } }\nMyFace { d FDP { "
    + FDP_BODY % (_fp(), TABLE) + " } }",
    H + "PROTO Tab [ field SFInt32 id 3 field MFNode m [ ] ] { FaceDefTables { fapID IS id faceDefMesh IS m } }\n"
    "Face { fdp FDP { " + FDP_BODY % (_fp(), "Tab { m [ FaceDefMesh { faceSceneGraphNode USE S intervalBorders "
                                      "[ 0 1000 ] coordIndex [ 0 ] displacements [ 0 -0.001 0 ] } ] }") + " } }",
])
def test_scenes_with_protos_for_fdp_face_or_tables_work_everywhere(text, tmp_path):
    sc = parse(text, "face.wrl")
    assert sc.diagnostics == []
    moved = FaceModel.from_scene(sc).deform({3: 512})[0][0]
    assert moved == pytest.approx([0, -0.015, 0], abs=1e-6)  # MNS = 30/1024 (D1), D9's numbers
    assert summary(sc)["faces"]
    from mpeg4fa.validate import validate

    assert not [f for f in validate(sc, motion=False) if f.severity == "error"]
    p = tmp_path / "face.wrl"
    p.write_text(text, encoding="utf-8")
    fap = tmp_path / "s.fap"
    fap.write_text("2.1 t 25 1\n" + " ".join(["0", "0", "1"] + ["0"] * 65) + "\n0 512\n", encoding="utf-8")
    for args in (["info", str(p)], ["validate", str(p), "--no-motion"],
                 ["decode", str(fap), "-m", str(p), "-o", str(tmp_path / "o.npz")]):
        r = subprocess.run([CLI, *args], capture_output=True, text=True)
        assert r.returncode == 0 and "Traceback" not in r.stderr, (args, r.stderr)
    pts = np.load(tmp_path / "o.npz")
    assert any(np.allclose(pts[k][0, 0], [0, -0.015, 0], atol=1e-6) for k in pts.files if pts[k].ndim == 3)


def test_type_sweep_every_node_field_inline_use_and_is():
    """Every SFNode/MFNode field x a few wrong node types x inline / USE / IS: a positioned warning (BIF001,
    D18 rule 1) or a positioned ParseError — never another exception; strict_bifs makes every one an error."""
    from mpeg4fa.scene._typesweep import sweep

    n = 0
    for owner, field, wrong, how, text in sweep():
        want = ndt.field_ndt(owner, field)
        for strict in (False, True):
            n += 1
            try:
                sc = parse(text, "t.wrl", strict_bifs=strict)
            except ParseError as exc:
                assert exc.lineno is not None and exc.colno is not None, (owner, field, how)
                continue
            assert not strict and want in ndt.SOFT_NDTS, (owner, field, wrong, how)
            diag = [d for d in sc.diagnostics if d.code == "BIF001"]
            assert diag and diag[0].line is not None, (owner, field, wrong, how)
            summary(sc)
            try:  # the decoder's model too: only mpeg4fa's own errors (no reshape or key errors, issue #29)
                FaceModel.from_scene(sc)
            except Mpeg4faError:
                pass
    assert n > 500


# --- writing: D18 rule 3 ---------------------------------------------------------------------------------------
def test_bt_output_has_one_ordered_group_with_worldinfo_inside():
    sc = parse(H + 'WorldInfo { title "t" }\n' + d18_scene("a")[len(H):], "face.wrl")
    bt = write(sc, "bt")
    back = parse(bt, "face.bt", strict_bifs=True)
    assert [r.type for r in back.roots] == ["OrderedGroup"]
    assert [c.type for c in back.roots[0].get("children")] == ["WorldInfo", "Face"]
    assert bt.startswith("OrderedGroup {")
    assert scenes_equal(back, to_bifs(sc, "bt"), names=False)
    # VRML keeps several top nodes; both forms decode alike
    wrl = parse(write(sc), "face.wrl", strict_bifs=True)
    assert [r.type for r in wrl.roots] == ["WorldInfo", "Face"]
    for s in (back, wrl):
        assert np.array_equal(FaceModel.from_scene(s).deform({3: 700})[0], FaceModel.from_scene(sc).deform({3: 700})[0])
    # the faithful form stays available
    assert scenes_equal(parse(write(sc, "bt", bifs=False), format="bt"), sc)


def test_geometry_directly_in_children_is_wrapped_in_a_shape():
    sc = parse(H + "Group { children [ DEF G IndexedFaceSet { } ] } FaceDefMesh { faceSceneGraphNode USE G }")
    assert len(sc.diagnostics) == 2
    typed = parse(write(sc), strict_bifs=True)
    grp, fdm = typed.roots
    assert grp.get("children")[0].type == "Shape" and fdm.get("faceSceneGraphNode") is grp.get("children")[0]
    assert grp.get("children")[0].def_name == "GShape"


def _strict_findings(path: Path) -> list:
    from mpeg4fa.validate import validate

    return [f for f in validate(path, strict_bifs=True, motion=False) if f.code.startswith(("BIF", "SYN"))]


def test_validate_strict_bifs_reports_every_ndt_finding(tmp_path):
    p = tmp_path / "face.wrl"
    p.write_text(d18_scene("a").replace("faceSceneGraph [", "faceSceneGraph [ DEF X IndexedFaceSet { } "),
                 encoding="utf-8")
    from mpeg4fa.validate import validate

    lenient = [f for f in validate(p, motion=False) if f.code == "BIF001"]
    strict = _strict_findings(p)
    assert [f.severity for f in lenient] == ["warning", "warning"]
    assert [(f.code, f.severity, f.line) for f in strict] == [("BIF001", "error", 4), ("BIF001", "error", 8)]
    r = subprocess.run([CLI, "validate", str(p), "--strict-bifs", "--no-motion"], capture_output=True, text=True)
    assert r.returncode == 2 and "BIF001" in r.stdout
    bt = tmp_path / "two.bt"
    bt.write_text("WorldInfo { }\nGroup { }\n", encoding="utf-8")
    assert [f.code for f in _strict_findings(bt) if f.code.startswith("BIF")] == ["BIF002"]


def test_everything_mpeg4fa_writes_passes_strict_bifs(tmp_path):
    from mpeg4fa.model import default_model_path

    assert _strict_findings(default_model_path()) == []
    r = subprocess.run([CLI, "validate", str(default_model_path()), "--strict-bifs", "--no-motion",
                        "--select", "BIF,SYN"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    small = tmp_path / "small.wrl"
    r = subprocess.run([CLI, "simplify", str(default_model_path()), "--target", "2000", "-o", str(small)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _strict_findings(small) == []
    for fmt in ("wrl", "bt"):
        out = tmp_path / f"d18.{fmt}"
        save(parse(d18_scene("a"), "face.wrl"), out)
        assert _strict_findings(out) == []


def test_importers_write_the_bifs_typed_form(tmp_path, realdata):
    out = tmp_path / "candide.wrl"
    r = subprocess.run([CLI, "import", "candide", str(realdata / "candide" / "candide3_stripped.wfm"), "-o", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _strict_findings(out) == []
    out = tmp_path / "mp.wrl"
    r = subprocess.run([CLI, "import", "obj", str(realdata / "mediapipe" / "canonical_face_model.obj"), "-o",
                        str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _strict_findings(out) == []


# --- mpeg4fa scene convert -------------------------------------------------------------------------------------
def test_scene_convert_vrml_bt_gz_and_bifs(tmp_path):
    src = tmp_path / "face.wrl"
    src.write_text(d18_scene("a"), encoding="utf-8")
    ref = FaceModel.from_scene(load(src)).deform({3: 400})[0]

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([CLI, "scene", "convert", *args], capture_output=True, text=True)

    r = run(str(src), str(tmp_path / "plain.bt"))          # faithful: only the syntax changes
    assert r.returncode == 0 and "BIF001" not in r.stdout and "not an SF3DNode" in r.stderr
    assert scenes_equal(load(tmp_path / "plain.bt"), load(src))
    r = run(str(src), str(tmp_path / "typed.bt.gz"), "--bifs", "-q")
    assert r.returncode == 0 and r.stderr == ""
    raw = (tmp_path / "typed.bt.gz").read_bytes()
    assert raw[:2] == b"\x1f\x8b" and gzip.decompress(raw).startswith(b"OrderedGroup {")
    assert _strict_findings(tmp_path / "typed.bt.gz") == []
    r = run(str(tmp_path / "typed.bt.gz"), str(tmp_path / "back.wrl"))
    assert r.returncode == 0 and (tmp_path / "back.wrl").read_text().startswith("#VRML V2.0 utf8\n")
    for p in ("plain.bt", "typed.bt.gz", "back.wrl"):
        assert np.array_equal(FaceModel.from_scene(load(tmp_path / p)).deform({3: 400})[0], ref)
    # bad input: one positioned line, exit 2, no output
    bad = tmp_path / "bad.wrl"
    bad.write_text(H + "Shape { geometry Transform { } }\n", encoding="utf-8")
    r = run(str(bad), str(tmp_path / "x.bt"), "--bifs")
    assert r.returncode == 2 and r.stderr.startswith(f"{bad}:2:18: error: Shape.geometry needs an SFGeometryNode")
    assert not (tmp_path / "x.bt").exists()
    r = run(str(src), str(tmp_path / "x.txt"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.txt").exists()


def test_scene_built_in_code_with_a_wrong_node_type_is_a_validation_error():
    tc = Node("TextureCoordinate", {"point": np.zeros((3, 2))})
    ifs = Node("IndexedFaceSet", {"coord": tc, "coordIndex": np.array([0, 1, 2, -1])})
    fdp = Node("FDP", {"faceSceneGraph": [Node("Shape", {"geometry": ifs})]})
    with pytest.raises(ValidationError, match="IndexedFaceSet.coord needs a Coordinate node, found TextureCoordinate"):
        FaceModel.from_scene(Scene([Node("Face", {"fdp": fdp})]))
    fdp = Node("FDP", {"featurePointsCoord": tc})
    with pytest.raises(ValidationError, match="featurePointsCoord needs a Coordinate node"):
        FaceModel.from_scene(Scene([Node("Face", {"fdp": fdp})]))
