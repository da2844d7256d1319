"""End to end (issue 6): a small VRML face scene + FAP stream → mpeg4fa decode → every exporter, read back
independently (GLB numpy reader, USD API, OBJ text) against the decoder's baked points."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa.export import FORMATS, write

import mpeg4fa.animate as animate
import mpeg4fa.model as model_mod
import mpeg4fa.scene as scene_mod

# D9 worked example extended: the Jaw IndexedFaceSet is USE'd twice (two instances of one Coordinate) under a
# Transform with center, scaleOrientation and non-uniform scale driven by FAP 48 (rotation, AU, D4), and a
# nested Transform; FAP 3 has a two-interval FaceDefMesh (D2 vertex-major, D3 overlaps of both signs).
WRL = """#VRML V2.0 utf8
Face {
  fdp FDP {
    faceDefTables [
      FaceDefTables { fapID 3 faceDefMesh [
        FaceDefMesh {
          faceSceneGraphNode DEF Jaw IndexedFaceSet {
            coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0, 1 1 0 ] } coordIndex [ 0 1 2 -1 1 3 2 -1 ] }
          intervalBorders [ -100 0 200 ] coordIndex [ 0 3 ]
          displacements [ 0 0.001 0, 0 -0.002 0, 0.001 0 0, 0 0 0.003 ] } ] }
      FaceDefTables { fapID 48 faceDefTransform [
        FaceDefTransform { fieldId 1 rotationDef 1 0 0 1 faceSceneGraphNode
          DEF Head Transform { center 0 -10 0 scaleOrientation 0 0 1 0.4 scale 1.2 0.9 1 translation 0 1 0
            children [ Shape { appearance Appearance { material Material { diffuseColor 0.8 0.6 0.5 } }
                               geometry USE Jaw }
                       DEF Side Transform { translation 2 0 0 children [ Shape { geometry USE Jaw } ] } ] } } ] }
    ]
    faceSceneGraph [ USE Head ]
  }
}
"""


@pytest.fixture(scope="module")
def anim():
    from mpeg4fa.fap import FapStream

    model = model_mod.FaceModel.from_scene(scene_mod.parse(WRL, "e2e.wrl"))
    s = FapStream.empty(6, fps=25.0)
    s.set_fap(3, np.array([0, 50, -80, 150, 300, 10.0]))
    s.set_fap(48, np.array([0, 10000, 20000, -5000, 0, 3000.0]))
    return animate.decode(model, s, table_units="model")


def test_decoded_animation_has_the_exact_form(anim):
    assert len(anim.meshes) == 2 and anim.meshes[0].coord == anim.meshes[1].coord == 0
    names = [t.name for t in anim.coords[0].targets]
    assert names == ["fap03_open_jaw_m0_i0", "fap03_open_jaw_m0_i1"]
    # D3 by hand: P = 50 at frame 1 moves vertex 0 by 50 × (0, −0.002, 0) in local coordinates.
    loc = anim.coords[0].neutral[0] + sum(anim.coords[0].weights[1, j] * t.deltas[list(t.indices).index(0)]
                                          for j, t in enumerate(anim.coords[0].targets))
    np.testing.assert_allclose(loc, [0, -0.1, 0], atol=1e-7)


def test_glb_and_gltf(anim, tmp_path):
    from test_export_gltf import assert_matches, validate

    for name in ("e2e.glb", "e2e.gltf"):
        write(anim, tmp_path / name)
        doc = assert_matches(anim, tmp_path / name)
        validate(tmp_path / name)
    assert "fap03_open_jaw_m0_i0_neg" in doc["meshes"][0]["extras"]["targetNames"]     # P = −80 at frame 2
    write(anim, tmp_path / "bake.glb", bake=True)
    assert_matches(anim, tmp_path / "bake.glb")


@pytest.mark.parametrize("kw", [{}, {"usd_skel": True}])
def test_usd(anim, tmp_path, kw):
    from pxr import Usd, UsdGeom, UsdSkel
    from test_export_usd import mesh_prims, validation_errors, world

    write(anim, tmp_path / "e2e.usdc", **kw)
    stage = Usd.Stage.Open(str(tmp_path / "e2e.usdc"))
    assert validation_errors(stage) == []
    prims = mesh_prims(stage)
    for m, mesh in enumerate(anim.meshes):
        for t, f in enumerate(anim.frame_numbers):
            code = Usd.TimeCode(float(f))
            pts = np.array(UsdGeom.Mesh(prims[m]).GetPointsAttr().Get(code), np.float64)
            if kw:
                sa = UsdSkel.Animation(stage.GetPrimAtPath("/Face/Skel/Anim"))
                chans = list(sa.GetBlendShapesAttr().Get())
                w = np.array(sa.GetBlendShapeWeightsAttr().Get(code))
                b = UsdSkel.BindingAPI(prims[m])
                for name, target in zip(b.GetBlendShapesAttr().Get(), b.GetBlendShapeTargetsRel().GetTargets()):
                    bs = UsdSkel.BlendShape(stage.GetPrimAtPath(target))
                    pts[np.array(bs.GetPointIndicesAttr().Get())] += w[chans.index(name)] * np.array(
                        bs.GetOffsetsAttr().Get())
            np.testing.assert_allclose(world(prims[m], pts, code), mesh.points[t], atol=1e-5 * 3)


def test_sequences(anim, tmp_path):
    from test_export import _read_obj

    files = write(anim, tmp_path / "obj", format="obj")
    objs, mtls, _ = _read_obj(files[2])
    assert list(objs) == ["Jaw", "Jaw_1"]
    np.testing.assert_allclose(objs["Jaw_1"], anim.meshes[1].points[1], atol=1e-6)
    assert "Kd 0.8 0.6 0.5" in (tmp_path / "obj" / "materials.mtl").read_text()
    assert len(write(anim, tmp_path / "ply", format="ply")) == anim.n_frames


def test_decoded_without_exact_form(tmp_path):
    """decode(exact=False) leaves coords empty: USD maps the baked points back through the Transforms and
    glTF bakes the deforming meshes (with a diagnostic); both still reproduce the decoder."""
    from mpeg4fa.fap import FapStream
    from test_export_gltf import assert_matches

    model = model_mod.FaceModel.from_scene(scene_mod.parse(WRL, "e2e.wrl"))
    s = FapStream.empty(4, fps=25.0)
    s.set_fap(3, np.array([0, 50, 120, 10.0]))
    s.set_fap(48, np.array([0, 10000, 2000, 0.0]))
    a = animate.decode(model, s, table_units="model", exact=False)
    assert a.coords == []
    notes: list = []
    write(a, tmp_path / "n.glb", diagnostics=notes)
    assert {d.code for d in notes} == {"gltf-no-exact-form"}
    assert_matches(a, tmp_path / "n.glb")
    from pxr import Usd, UsdGeom
    from test_export_usd import mesh_prims, world

    write(a, tmp_path / "n.usda")
    stage = Usd.Stage.Open(str(tmp_path / "n.usda"))
    for m, prim in mesh_prims(stage).items():
        for t, f in enumerate(a.frame_numbers):
            code = Usd.TimeCode(float(f))
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(code), np.float64)
            np.testing.assert_allclose(world(prim, pts, code), a.meshes[m].points[t], atol=3e-5)


def test_cli_decode_to_glb_and_usd(tmp_path):
    """`mpeg4fa decode STREAM -m SCENE -o OUT` through the registry: GLB and USD equal the CLI's own NPZ."""
    from mpeg4fa.cli import main
    from mpeg4fa.fap import FapStream, write_fap
    from test_export_gltf import evaluate, load

    (tmp_path / "face.wrl").write_text(WRL, encoding="utf-8")
    s = FapStream.empty(5, fps=25.0)
    s.set_fap(3, np.array([0, 50, 120, 200, 10.0]))
    s.set_fap(48, np.array([0, 10000, 2000, 0, -3000.0]))
    write_fap(s, tmp_path / "s.fap")
    base = ["decode", str(tmp_path / "s.fap"), "-m", str(tmp_path / "face.wrl"), "--table-units", "model",
            "--no-progress", "-q", "-o"]
    for out in ("a.npz", "a.glb", "a.usdc"):
        assert main(base + [str(tmp_path / out)]) == 0, out
    with np.load(tmp_path / "a.npz") as z:
        npz = [z["points_000"], z["points_001"]]
        times = z["time"]
    doc, blob = load(tmp_path / "a.glb")
    got = evaluate(doc, blob, times)
    for m in range(2):
        np.testing.assert_allclose(got[m], npz[m], atol=3e-5)
    from pxr import Usd, UsdGeom
    from test_export_usd import mesh_prims, world

    stage = Usd.Stage.Open(str(tmp_path / "a.usdc"))
    for m, prim in mesh_prims(stage).items():
        code = Usd.TimeCode(3.0)
        pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(code), np.float64)
        np.testing.assert_allclose(world(prim, pts, code), npz[m][3], atol=3e-5)


def test_glb_matches_the_decoders_npz(anim, tmp_path):
    """The issue's criterion: GLB weights and channels evaluated at each frame time give the NPZ points."""
    from test_export_gltf import evaluate, load

    files = write(anim, tmp_path / "a.npz")
    assert files == [tmp_path / "a.npz"] and FORMATS["npz"].suffixes == (".npz",)
    write(anim, tmp_path / "a.glb")
    with np.load(tmp_path / "a.npz") as z:
        npz = [z[f"points_{m:03d}"] for m in range(len(anim.meshes))]
        times = z["time"]
    doc, blob = load(tmp_path / "a.glb")
    got = evaluate(doc, blob, times)
    allp = np.concatenate([p.reshape(-1, 3) for p in npz])
    tol = 1e-5 * float(np.linalg.norm(allp.max(0) - allp.min(0)))
    for m, pts in enumerate(npz):
        assert np.abs(got[m] - pts).max() <= tol
