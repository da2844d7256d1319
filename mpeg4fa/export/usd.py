"""USD writer (``.usdc``/``.usd`` crate, ``.usda`` text) with usd-core.

Layout: ``/Face`` (default prim; a ``SkelRoot`` with ``usd_skel=True``, else an ``Xform``), one ``Xform`` per
faceSceneGraph Transform nested as in the scene, and one ``Mesh`` per IndexedFaceSet instance under its
innermost Transform.  ``timeCodesPerSecond = framesPerSecond = fps`` and time code = stream frame number
(start/end = first/last frame).  Y up (MPEG-4's face frame), ``metersPerUnit`` from ``meters_per_unit``
(default: ``animation.meta["meters_per_unit"]`` or 0.001, i.e. millimetre models).

* Transforms (D4, D9): the VRML product T·C·R·SR·S·SR⁻¹·C⁻¹ as double-precision xformOps
  ``translate``, ``translate:pivot``, ``orient``, ``orient:scaleOrientation``, ``scale``,
  ``!invert!orient:scaleOrientation``, ``!invert!translate:pivot`` (ops that are identity are left out);
  only ops that change get time samples.
* Meshes: local points (the deformed Coordinate, before Transforms) time-sampled per frame, with extents;
  faces, ``displayColor`` (constant Shape colour or per-vertex colours), ``st`` texture coordinates.
* ``usd_skel=True``: each deformable Coordinate's targets become ``UsdSkel.BlendShape`` prims under every mesh
  using it (sparse ``offsets`` + ``pointIndices``), driven by one ``SkelAnimation`` whose time-sampled
  ``blendShapeWeights`` are the exact D3 weights (non-negative, normalised as in the glTF writer), bound
  through an empty ``Skeleton``; the mesh points stay the neutral ones.
* Audio (``audio=WAV``): a ``UsdMedia.SpatialAudio`` prim ``/Face/Audio`` (non-spatial, start time code 0 =
  animation time 0, where the stream's frame numbers count from) plus ``customLayerData["mpeg4fa:audio"]``.
"""

from __future__ import annotations

import os

from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from .._io import atomic_path
from ..errors import MissingDependencyError
from ._common import (Progress, axis_angle_to_quat, check_animation, exact_targets, extents, iterate, local_chunks,
                      local_is_static, local_points, mesh_color, quat_continuous, quat_normalize, read_audio,
                      unique_names, without_missing_exact)

CHUNK = 256  # frames of local points evaluated at a time


def _prim_names(names: list[str], fallback: str, taken: set[str] | None = None) -> list[str]:
    """Valid, sibling-unique USD prim names."""
    return unique_names(names, fallback, identifier=True, taken=taken)


def _moving(a: np.ndarray) -> bool:
    return a.shape[0] > 1 and bool(np.any(a != a[:1]))


def build(animation: Any, *, audio: Any = None, usd_skel: bool = False, meters_per_unit: float | None = None,
          progress: Progress | None = None, audio_relative_to: Path | None = None) -> Any:
    """An in-memory ``Usd.Stage`` holding ``animation`` (see the module docs)."""
    # Time-code values need crate 0.9; writing it from the start keeps USD from printing an "upgrading crate
    # file" warning on stderr (the library stays quiet).  Read by USD once, when pxr is first imported.
    os.environ.setdefault("USD_WRITE_NEW_USDC_FILES_AS_VERSION", "0.9.0")
    os.environ.setdefault("TF_ENV_SETTING_ALERTS_ENABLED", "0")  # no banner about the setting above
    try:
        from pxr import Gf, Sdf, Usd, UsdGeom, UsdMedia, UsdSkel, Vt
    except ImportError:  # pragma: no cover
        raise MissingDependencyError("USD export needs usd-core: pip install usd-core") from None
    animation = without_missing_exact(animation)
    check_animation(animation, points=[m for m, x in enumerate(animation.meshes) if x.coord < 0])
    anim = animation
    audio_info = read_audio(audio)
    frames = np.asarray(anim.frame_numbers, np.int64)
    codes = [Usd.TimeCode(float(f)) for f in frames]
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    mpu = meters_per_unit if meters_per_unit is not None else float(anim.meta.get("meters_per_unit", 0.001))
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    stage.SetTimeCodesPerSecond(float(anim.fps))
    stage.SetFramesPerSecond(float(anim.fps))
    if len(frames):
        stage.SetStartTimeCode(float(frames[0]))
        stage.SetEndTimeCode(float(frames[-1]))
    root_path = Sdf.Path("/Face")
    root = (UsdSkel.Root.Define(stage, root_path) if usd_skel else UsdGeom.Xform.Define(stage, root_path)).GetPrim()
    stage.SetDefaultPrim(root)
    layer_data: dict[str, Any] = {"mpeg4fa:version": __version__, "mpeg4fa:fps": float(anim.fps),
                                  "mpeg4fa:form": "usd_skel" if usd_skel else "points"}
    for k, v in anim.meta.items():
        if isinstance(v, (str, int, float, bool)):
            layer_data[f"mpeg4fa:meta:{k}"] = v

    # 1. Transforms.
    paths: dict[int, Sdf.Path] = {-1: root_path}
    children: dict[int, set[str]] = {-1: {"Skel", "Audio"}}     # prim names taken under each parent
    for i, tr in enumerate(anim.transforms):
        parent = paths[tr.parent]
        name = _prim_names([tr.name], "transform", children.setdefault(tr.parent, set()))[0]
        children[tr.parent].add(name)
        xf = UsdGeom.Xform.Define(stage, parent.AppendChild(name))
        paths[i] = xf.GetPath()
        c = np.asarray(tr.center, np.float64).reshape(3)
        sr = axis_angle_to_quat(np.asarray(tr.scale_orientation, np.float64).reshape(4))
        t = np.asarray(tr.translation, np.float64)
        r = quat_continuous(quat_normalize(np.asarray(tr.rotation, np.float64)))   # USD slerps between samples
        s = np.asarray(tr.scale, np.float64)
        dbl = UsdGeom.XformOp.PrecisionDouble
        if _moving(t) or np.any(t[0] != 0):
            op = xf.AddTranslateOp(dbl)
            _set_vec(op, t, codes, Gf.Vec3d)
        has_pivot = bool(np.any(c != 0))
        if has_pivot:
            xf.AddTranslateOp(dbl, "pivot").Set(Gf.Vec3d(*c))
        if _moving(r) or np.any(r[0] != [0, 0, 0, 1]):
            op = xf.AddOrientOp(dbl)
            if _moving(r):
                for k, code in enumerate(codes):
                    op.Set(Gf.Quatd(r[k, 3], Gf.Vec3d(*r[k, :3])), code)
            else:
                op.Set(Gf.Quatd(r[0, 3], Gf.Vec3d(*r[0, :3])))
        has_so = abs(sr[3]) < 1.0 and (_moving(s) or np.any(s[0] != s[0, 0]))
        if has_so:
            xf.AddOrientOp(dbl, "scaleOrientation").Set(Gf.Quatd(sr[3], Gf.Vec3d(*sr[:3])))
        if _moving(s) or np.any(s[0] != 1):
            op = xf.AddScaleOp(dbl)
            _set_vec(op, s, codes, Gf.Vec3d)
        if has_so:
            xf.AddOrientOp(dbl, "scaleOrientation", isInverseOp=True)
        if has_pivot:
            xf.AddTranslateOp(dbl, "pivot", isInverseOp=True)

    # 2. Meshes.
    skel_path = root_path.AppendChild("Skel")
    channels: list[str] = []
    channel_weights: list[np.ndarray] = []
    coord_channels: dict[int, tuple[list[str], list[np.ndarray], list[np.ndarray]]] = {}
    if usd_skel:
        for c_i, coord in enumerate(anim.coords):
            if not coord.targets:
                continue
            names, idx, dls, w = exact_targets(coord)
            chan = _prim_names([f"c{c_i}_{n}" for n in names], "shape", set(channels))
            channels.extend(chan)
            channel_weights.append(w)
            coord_channels[c_i] = (chan, idx, dls)
    n_chunks = -(-anim.n_frames // CHUNK)
    for m in range(len(anim.meshes)):
        mesh = anim.meshes[m]
        parent = paths[mesh.transform]
        name = _prim_names([mesh.name], "mesh", children.setdefault(mesh.transform, set()))[0]
        children[mesh.transform].add(name)
        um = UsdGeom.Mesh.Define(stage, parent.AppendChild(name))
        um.GetPrim().SetCustomDataByKey("mpeg4fa:meshInstance", m)
        faces = np.asarray(mesh.faces, np.int32)
        um.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, np.int32)))
        um.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.ravel()))
        um.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        um.CreateDoubleSidedAttr(True)
        skel_shapes = usd_skel and mesh.coord in coord_channels
        p_attr = um.CreatePointsAttr()
        e_attr = um.CreateExtentAttr()
        if skel_shapes or local_is_static(anim, m):
            if skel_shapes:
                pts0 = np.asarray(anim.coords[mesh.coord].neutral, np.float32)
            else:
                pts0 = local_points(anim, m, slice(0, 1))[0].astype(np.float32)
            p_attr.Set(Vt.Vec3fArray.FromNumpy(pts0))
            e_attr.Set(Vt.Vec3fArray.FromNumpy(np.stack([pts0.min(0), pts0.max(0)])))
        else:
            for start, pts in iterate(local_chunks(anim, m, CHUNK), n_chunks,
                                      f"USD {name} ({anim.n_frames} frames)", progress):
                lo, hi = extents(pts)
                for k in range(len(pts)):
                    code = codes[start + k]
                    p_attr.Set(Vt.Vec3fArray.FromNumpy(pts[k]), code)
                    e_attr.Set(Vt.Vec3fArray.FromNumpy(np.stack([lo[k], hi[k]])), code)
        if mesh.vertex_colors is not None:
            pv = um.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
            pv.Set(Vt.Vec3fArray.FromNumpy(np.clip(np.asarray(mesh.vertex_colors, np.float32), 0, 1)))
        else:
            pv = um.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant)
            pv.Set(Vt.Vec3fArray([Gf.Vec3f(*mesh_color(mesh))]))
        if mesh.texcoords is not None:
            st = UsdGeom.PrimvarsAPI(um).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                       UsdGeom.Tokens.vertex)
            st.Set(Vt.Vec2fArray.FromNumpy(np.asarray(mesh.texcoords, np.float32)))
        if skel_shapes:
            chan, idx, dls = coord_channels[mesh.coord]
            targets = []
            for name_j, ind, d in zip(chan, idx, dls):
                bs = UsdSkel.BlendShape.Define(stage, um.GetPath().AppendChild(name_j))
                bs.CreateOffsetsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(d, np.float32)))
                bs.CreatePointIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(ind, np.int32)))
                targets.append(bs.GetPath())
            binding = UsdSkel.BindingAPI.Apply(um.GetPrim())
            binding.CreateSkeletonRel().SetTargets([skel_path])
            binding.CreateBlendShapesAttr(Vt.TokenArray(chan))
            binding.CreateBlendShapeTargetsRel().SetTargets(targets)

    # 3. Skeleton + animation of the blend-shape weights.
    if usd_skel and channels:
        skel = UsdSkel.Skeleton.Define(stage, skel_path)
        skel.CreateJointsAttr(Vt.TokenArray([]))
        skel.CreateBindTransformsAttr(Vt.Matrix4dArray([]))
        skel.CreateRestTransformsAttr(Vt.Matrix4dArray([]))
        sa = UsdSkel.Animation.Define(stage, skel_path.AppendChild("Anim"))
        sa.CreateJointsAttr(Vt.TokenArray([]))
        sa.CreateBlendShapesAttr(Vt.TokenArray(channels))
        w_all = np.concatenate(channel_weights, axis=1).astype(np.float32)
        w_attr = sa.CreateBlendShapeWeightsAttr()
        for k, code in enumerate(codes):
            w_attr.Set(Vt.FloatArray.FromNumpy(w_all[k]), code)
        sb = UsdSkel.BindingAPI.Apply(skel.GetPrim())
        sb.CreateAnimationSourceRel().SetTargets([sa.GetPath()])

    # 4. Audio.
    if audio_info is not None:
        info = audio_info.as_dict(audio_relative_to)
        sound = UsdMedia.SpatialAudio.Define(stage, root_path.AppendChild("Audio"))
        sound.CreateFilePathAttr(Sdf.AssetPath(info["uri"]))
        sound.CreateAuralModeAttr(UsdMedia.Tokens.nonSpatial)
        sound.CreatePlaybackModeAttr(UsdMedia.Tokens.onceFromStartToEnd)
        sound.CreateStartTimeAttr(Sdf.TimeCode(0.0))             # WAV sample 0 = animation time 0 = code 0
        sound.CreateEndTimeAttr(Sdf.TimeCode(audio_info.duration * float(anim.fps)))
        layer_data["mpeg4fa:audio"] = {k: v for k, v in info.items()}
    stage.GetRootLayer().customLayerData = layer_data
    return stage


def _set_vec(op: Any, values: np.ndarray, codes: list, vec: Any) -> None:
    if _moving(values):
        for k, code in enumerate(codes):
            op.Set(vec(*values[k]), code)
    else:
        op.Set(vec(*values[0]))


def write(animation: Any, path: Path, *, audio: Any = None, usd_skel: bool = False,
          meters_per_unit: float | None = None, progress: Progress | None = None, format: str | None = None,
          **_: Any) -> list[Path]:
    """Write ``animation`` to ``path`` as USD: text for ``.usda`` (or ``format="usda"``), else crate.

    Options: ``audio`` (WAV), ``usd_skel`` (blend shapes instead of time-sampled points), ``meters_per_unit``,
    ``progress``.  Returns ``[path]``.
    """
    path = Path(path)
    stage = build(animation, audio=audio, usd_skel=usd_skel, meters_per_unit=meters_per_unit, progress=progress,
                  audio_relative_to=path.parent)
    text = (format or "").lower() == "usda" or (format is None and path.suffix.lower() == ".usda")
    with atomic_path(path) as tmp:
        if not stage.GetRootLayer().Export(str(tmp), args={"format": "usda" if text else "usdc"}):
            from ..errors import ExportError

            raise ExportError(f"{path}: USD could not write the layer")
    return [path]
