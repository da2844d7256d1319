"""USD export (issue 6): UsdValidation clean, time codes at fps, and points read back through the USD API
(points × ComputeLocalToWorldTransform, or UsdSkel blend shapes) equal to the decoder's baked points."""

from __future__ import annotations

import wave

import numpy as np
import pytest

from mpeg4fa.errors import ExportError
from mpeg4fa.export import write
from mpeg4fa.testing.animations import synthetic_animation

import pxr
from pxr import Sdf, Usd, UsdGeom, UsdMedia, UsdSkel, UsdValidation  # noqa: E402


@pytest.fixture(scope="module")
def anim():
    return synthetic_animation(n_frames=8)


def size(anim) -> float:
    allp = np.concatenate([m.points.reshape(-1, 3) for m in anim.meshes])
    return float(np.linalg.norm(allp.max(0) - allp.min(0)))


def validation_errors(stage) -> list[str]:
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [e.GetMessage() for e in ctx.Validate(stage)]


def mesh_prims(stage) -> dict[int, Usd.Prim]:
    return {p.GetCustomDataByKey("mpeg4fa:meshInstance"): p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)}


def world(prim, pts: np.ndarray, code) -> np.ndarray:
    m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(code))   # row-vector convention
    return pts @ m[:3, :3] + m[3, :3]


@pytest.mark.parametrize("name", ["face.usda", "face.usdc"])
def test_points_read_back_equal_decoder(anim, tmp_path, name):
    path = tmp_path / name
    assert write(anim, path) == [path]
    stage = Usd.Stage.Open(str(path))
    assert validation_errors(stage) == []
    assert stage.GetTimeCodesPerSecond() == anim.fps and stage.GetFramesPerSecond() == anim.fps
    assert stage.GetStartTimeCode() == anim.frame_numbers[0] and stage.GetEndTimeCode() == anim.frame_numbers[-1]
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    prims = mesh_prims(stage)
    assert sorted(prims) == list(range(len(anim.meshes)))
    tol = 1e-5 * size(anim)
    for m, mesh in enumerate(anim.meshes):
        attr = UsdGeom.Mesh(prims[m]).GetPointsAttr()
        for t, f in enumerate(anim.frame_numbers):
            code = Usd.TimeCode(float(f))
            got = world(prims[m], np.array(attr.Get(code), np.float64), code)
            assert np.abs(got - mesh.points[t]).max() <= tol, (mesh.name, t)
    assert str(prims[0].GetPath()) == "/Face/Head/Jaw/Skin"
    color = UsdGeom.Mesh(prims[0]).GetDisplayColorPrimvar()
    assert color.GetInterpolation() == UsdGeom.Tokens.constant
    np.testing.assert_allclose(np.array(color.Get())[0], [0.9, 0.7, 0.6], atol=1e-6)
    eye = UsdGeom.Mesh(prims[2]).GetDisplayColorPrimvar()
    assert eye.GetInterpolation() == UsdGeom.Tokens.vertex


def test_xform_ops_double_and_only_moving_sampled(anim, tmp_path):
    path = tmp_path / "f.usda"
    write(anim, path)
    stage = Usd.Stage.Open(str(path))
    head = UsdGeom.Xformable(stage.GetPrimAtPath("/Face/Head"))
    ops = {op.GetOpName(): op for op in head.GetOrderedXformOps()}
    assert list(ops) == ["xformOp:translate", "xformOp:translate:pivot", "xformOp:orient",
                         "xformOp:orient:scaleOrientation", "xformOp:scale",
                         "!invert!xformOp:orient:scaleOrientation", "!invert!xformOp:translate:pivot"]
    assert all(op.GetPrecision() == UsdGeom.XformOp.PrecisionDouble for op in ops.values())
    assert ops["xformOp:orient"].GetNumTimeSamples() == anim.n_frames
    assert ops["xformOp:translate"].GetNumTimeSamples() == 0                  # Head translation is static
    eye = UsdGeom.Mesh(mesh_prims(stage)[2])
    assert eye.GetPointsAttr().GetNumTimeSamples() == 0                       # static Coordinate


def test_usd_skel_blend_shapes(anim, tmp_path):
    path = tmp_path / "skel.usda"
    write(anim, path, usd_skel=True)
    stage = Usd.Stage.Open(str(path))
    assert validation_errors(stage) == []
    root = UsdSkel.Root(stage.GetPrimAtPath("/Face"))
    assert root
    cache = UsdSkel.Cache()
    cache.Populate(root, Usd.PrimDefaultPredicate)
    sa = UsdSkel.Animation(stage.GetPrimAtPath("/Face/Skel/Anim"))
    channels = list(sa.GetBlendShapesAttr().Get())
    prims = mesh_prims(stage)
    tol = 1e-5 * size(anim)
    for m in (0, 1):                                       # the two instances of the deformable Coordinate
        prim = prims[m]
        query = cache.GetSkinningQuery(prim)
        assert query and query.HasBlendShapes()
        binding = UsdSkel.BindingAPI(prim)
        names = list(binding.GetBlendShapesAttr().Get())
        targets = binding.GetBlendShapeTargetsRel().GetTargets()
        assert len(names) == len(targets) and any("fap04_lower_t_midlip_m0_i2" in n for n in names)
        neutral = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), np.float64)
        for t, f in enumerate(anim.frame_numbers):
            code = Usd.TimeCode(float(f))
            w_all = np.array(sa.GetBlendShapeWeightsAttr().Get(code), np.float64)
            assert w_all.min() >= 0 and w_all.max() <= 1 + 1e-6
            p = neutral.copy()
            for name, target in zip(names, targets):
                bs = UsdSkel.BlendShape(stage.GetPrimAtPath(target))
                idx = np.array(bs.GetPointIndicesAttr().Get(), np.int64)
                p[idx] += w_all[channels.index(name)] * np.array(bs.GetOffsetsAttr().Get(), np.float64)
            got = world(prim, p, code)
            assert np.abs(got - anim.meshes[m].points[t]).max() <= tol


def test_usd_skel_through_blend_shape_query(anim, tmp_path):
    """UsdSkel's own evaluation (anim query → mapper → BlendShapeQuery.ComputeDeformedPoints) agrees."""
    from pxr import Vt

    path = tmp_path / "skel.usdc"
    write(anim, path, usd_skel=True)
    stage = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(stage.GetPrimAtPath("/Face")), Usd.PrimDefaultPredicate)
    anim_q = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Face/Skel"))).GetAnimQuery()
    prim = mesh_prims(stage)[0]
    skin_q = cache.GetSkinningQuery(prim)
    bs_q = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(prim))
    for t, f in enumerate(anim.frame_numbers):
        code = Usd.TimeCode(float(f))
        w = skin_q.GetBlendShapeMapper().Remap(anim_q.ComputeBlendShapeWeights(code))
        sub, imap, smap = bs_q.ComputeSubShapeWeights(w)
        pts = Vt.Vec3fArray(UsdGeom.Mesh(prim).GetPointsAttr().Get())
        assert bs_q.ComputeDeformedPoints(sub, imap, smap, bs_q.ComputeBlendShapePointIndices(),
                                          bs_q.ComputeSubShapePointOffsets(), pts)
        got = world(prim, np.array(pts, np.float64), code)
        assert np.abs(got - anim.meshes[0].points[t]).max() <= 1e-5 * size(anim)


def test_audio_prim_and_metadata(anim, tmp_path):
    wav = tmp_path / "voice.wav"
    with wave.open(str(wav), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(8000)
        w.writeframes(bytes(2 * 4000))
    write(anim, tmp_path / "a.usda", audio=wav)
    stage = Usd.Stage.Open(str(tmp_path / "a.usda"))
    assert validation_errors(stage) == []
    sound = UsdMedia.SpatialAudio(stage.GetPrimAtPath("/Face/Audio"))
    assert sound.GetFilePathAttr().Get().path == "voice.wav"
    assert sound.GetAuralModeAttr().Get() == UsdMedia.Tokens.nonSpatial
    assert anim.frame_numbers[0] == 3 and sound.GetStartTimeAttr().Get() == 0.0   # time 0, not the first frame
    assert sound.GetEndTimeAttr().Get() == pytest.approx(0.5 * anim.fps)
    meta = stage.GetRootLayer().customLayerData["mpeg4fa:audio"]
    assert meta["sampleRate"] == 8000 and meta["duration"] == 0.5


def test_prim_names_do_not_collide(tmp_path):
    """A mesh named like a Transform (or the reserved Skel/Audio) under the same parent gets its own prim."""
    a = synthetic_animation(n_frames=3)
    a.meshes[2].name = "Jaw"                              # the Eye mesh sits under Head, beside Transform Jaw
    a.meshes[3].transform = -1
    a.meshes[3].name = "Skel"
    a.meshes[3].points = a.meshes[3].points.copy()
    write(a, tmp_path / "n.usda", usd_skel=True)
    stage = Usd.Stage.Open(str(tmp_path / "n.usda"))
    prims = mesh_prims(stage)
    assert str(prims[2].GetPath()) == "/Face/Head/Jaw_1" and stage.GetPrimAtPath("/Face/Head/Jaw").IsA(UsdGeom.Xform)
    assert str(prims[3].GetPath()) == "/Face/Skel_1" and validation_errors(stage) == []


def test_usda_by_format_name_and_failure_leaves_nothing(anim, tmp_path, monkeypatch):
    write(anim, tmp_path / "t.usd", format="usda")
    assert (tmp_path / "t.usd").read_bytes().startswith(b"#usda 1.0")
    write(anim, tmp_path / "c.usd")
    assert (tmp_path / "c.usd").read_bytes().startswith(b"PXR-USDC")
    monkeypatch.setattr(Sdf.Layer, "Export", lambda self, *a, **k: False)
    with pytest.raises(ExportError, match="could not write"):
        write(anim, tmp_path / "x.usdc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.usd", "t.usd"]
