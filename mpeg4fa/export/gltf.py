"""glTF 2.0 writer (``.glb`` binary, ``.gltf`` JSON with an embedded base64 buffer), built with pygltflib.

**Exact FaceDefTables form** (default).  A FaceDefMesh moves listed vertex k by Σ_j ℓ_j(P)·s_f·D[k][j] (D3),
linear in the overlap lengths ℓ_j(P), so each (table, FaceDefMesh, interval) becomes one morph target whose
animated weight reproduces the decoder exactly under glTF's linear morph blending:

* one glTF mesh per (Coordinate, faces, material): the Coordinate's neutral local points plus one morph target
  per ``DeformedCoord.targets`` entry (sparse accessors when a target lists few vertices).  Mesh instances that
  USE one Coordinate share its POSITION and target accessors.  ``extras.targetNames`` carry the target names
  (FAP name and interval).
* Weights are made non-negative and normalised (Blender clamps negative shape-key values to 0,
  KhronosGroup/glTF-Blender-IO#1364): a target whose weight takes both signs is split into ``…`` and
  ``…_neg`` (negated deltas); each target's deltas are multiplied by σ = max(interval length, max |weight|),
  its weights divided by σ, so the weights stay within [0, 1] and the product is unchanged.
* FaceDefTransform motion (D4): each VRML Transform T·C·R·SR·S·SR⁻¹·C⁻¹ becomes node A (translation t + c,
  rotation R·SR, scale s) with child node B (rotation SR⁻¹, translation −SR⁻¹·c), B omitted when c = 0 and
  SR = identity.  Only channels that change get animation channels.

**Bake** (``bake=True``, or a Coordinate with more targets than ``max_targets`` after dropping unused ones
and merging targets with identical weight tracks):
each mesh instance is placed in the Face frame with frame 0 as its base and one morph target per later frame;
at frame k's time only target k has weight 1 (LINEAR interpolation blends two neighbouring frames), so at most
two weights are non-zero at any time.  Bake files grow with T × N: use them for short clips.  Meshes of an
Animation decoded without the exact form (``exact=False``) are baked when they deform (a diagnostic says so).

The document is built from pygltflib objects; bufferViews/accessors are plain dicts and the GLB container is
written here (``to_dict``, ``write_glb``): pygltflib's serialiser deep-copies and costs more than the data.

Audio (``audio=WAV``): recorded in the top-level ``extras.audio`` (uri relative to the output's folder when
possible, sample rate, channels, duration, ``startTime`` 0 = animation time 0).
"""

from __future__ import annotations

import base64
import dataclasses
import json
import struct
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from .._io import atomic_path
from ..errors import Diagnostic, ExportError, MissingDependencyError
from ._common import (Progress, axis_angle_to_quat, check_animation, exact_targets, iterate, local_is_static,
                      local_points, mesh_color, quat_conj, quat_continuous, quat_mul, quat_normalize,
                      quat_to_matrix, read_audio, unique_names, without_missing_exact)

FLOAT, UINT, USHORT = 5126, 5125, 5123
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963


class _Blob:
    """The binary buffer with its bufferViews and accessors.  These two lists are plain JSON dicts (they
    are the bulk of a document: building hundreds of pygltflib objects costs more than the data); the rest
    of the document is made of pygltflib objects."""

    def __init__(self) -> None:
        self.parts: list[Any] = []                              # bytes / uint8 arrays, 4-byte aligned
        self.size = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, data: np.ndarray, target: int | None = None) -> int:
        pad = -self.size % 4
        if pad:
            self.parts.append(bytes(pad))
            self.size += pad
        raw = np.ascontiguousarray(data)
        v = {"buffer": 0, "byteOffset": self.size, "byteLength": raw.nbytes}
        if target is not None:
            v["target"] = target
        self.views.append(v)
        self.parts.append(raw.reshape(-1).view(np.uint8))       # no copy: written as is
        self.size += raw.nbytes
        return len(self.views) - 1

    def _add(self, acc: dict, name: str | None) -> int:
        if name:
            acc["name"] = name
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def accessor(self, data: np.ndarray, kind: str, target: int | None = None, minmax: bool = False,
                 component: int = FLOAT, name: str | None = None) -> int:
        a = np.asarray(data)
        acc: dict[str, Any] = {"bufferView": self.view(a, target), "componentType": component, "count": len(a),
                               "type": kind}
        if minmax and a.size:
            flat = a.reshape(len(a), -1)
            acc["min"] = flat.min(0).tolist()
            acc["max"] = flat.max(0).tolist()
        return self._add(acc, name)

    def sparse(self, count: int, kind: str, indices: np.ndarray, values: np.ndarray, name: str | None = None,
               minmax: bool = False, bounds: tuple[np.ndarray, np.ndarray] | None = None) -> int:
        """A float accessor of ``count`` zeros with ``values`` at sorted ``indices`` (K,) (glTF sparse).
        ``bounds``: the values' (min, max) per component when the caller has them already."""
        v = np.asarray(values, np.float32)
        acc: dict[str, Any] = {"componentType": FLOAT, "count": count, "type": kind}
        if len(v):
            acc["sparse"] = {"count": len(v),
                             "indices": {"bufferView": self.view(np.asarray(indices, np.uint32)),
                                         "componentType": UINT},
                             "values": {"bufferView": self.view(v)}}
        if minmax:
            width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[kind]
            flat = v.reshape(len(v), width)
            if bounds is not None and len(v):
                lo, hi = (np.asarray(b, np.float32) for b in bounds)
            else:
                lo = flat.min(0) if len(v) else np.zeros(width, np.float32)
                hi = flat.max(0) if len(v) else np.zeros(width, np.float32)
            if len(v) < count:                               # the implicit zeros count too
                lo, hi = np.minimum(lo, 0), np.maximum(hi, 0)
            acc["min"], acc["max"] = lo.tolist(), hi.tolist()
        return self._add(acc, name)

    def targets(self, n: int, indices: list[np.ndarray], deltas: list[np.ndarray], names: list[str]) -> list[int]:
        """Morph-target POSITION accessors for many targets of one coordinate set at once (what
        :meth:`target` does per target, with the sorting and the min/max of all of them in a few array
        passes: a face model has hundreds of small targets)."""
        k = len(indices)
        if k == 0:
            return []
        counts = np.array([len(i) for i in indices], np.int64)
        if not counts.all():                       # an empty target: the per-target path keeps it simple
            return [self.target(n, i, d, name=nm) for i, d, nm in zip(indices, deltas, names)]
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        idx = np.concatenate([np.asarray(i, np.int64) for i in indices])
        d = np.concatenate([np.asarray(x, np.float32).reshape(-1, 3) for x in deltas])
        seg = np.repeat(np.arange(k, dtype=np.int64), counts)
        order = np.argsort(seg * (n + 1) + idx, kind="stable")    # by target, then by vertex (stable)
        idx, d = idx[order], d[order]
        lo, hi = np.minimum.reduceat(d, starts, axis=0), np.maximum.reduceat(d, starts, axis=0)
        out = []
        for j in range(k):
            a, b = int(starts[j]), int(starts[j] + counts[j])
            if counts[j] * 2 < n:
                out.append(self.sparse(n, "VEC3", idx[a:b], d[a:b], names[j], minmax=True, bounds=(lo[j], hi[j])))
            else:                                  # (rare: a target moving half the vertices or more)
                out.append(self.target(n, idx[a:b], d[a:b], name=names[j]))
        return out

    def target(self, n: int, indices: np.ndarray, deltas: np.ndarray, name: str | None = None) -> int:
        """A morph-target POSITION accessor: sparse when it lists under half the vertices, else dense."""
        order = np.argsort(indices, kind="stable")
        idx = np.asarray(indices, np.int64)[order]
        d = np.asarray(deltas, np.float32)[order]
        if len(idx) * 2 < n:
            return self.sparse(n, "VEC3", idx, d, name, minmax=True)
        dense = np.zeros((n, 3), np.float32)
        dense[idx] = d
        return self.accessor(dense, "VEC3", ARRAY_BUFFER, minmax=True, name=name)


def merge_equal_weights(names: list[str], idx: list[np.ndarray], dls: list[np.ndarray], w: np.ndarray
                        ) -> tuple[list[str], list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Merge targets whose weight tracks are identical (e.g. left/right FAPs mirrored by D7) into one target
    with the summed deltas on the union of their vertices: exact, since w·d₁ + w·d₂ = w·(d₁ + d₂).
    Names are joined with ``+``."""
    groups: dict[bytes, list[int]] = {}
    for j in range(w.shape[1]):
        groups.setdefault(np.ascontiguousarray(w[:, j]).tobytes(), []).append(j)
    out_n, out_i, out_d, cols = [], [], [], []
    for js in groups.values():
        union = np.unique(np.concatenate([idx[j] for j in js]))
        d = np.zeros((len(union), 3))
        for j in js:
            d[np.searchsorted(union, idx[j])] += dls[j]
        out_n.append("+".join(names[j] for j in js))
        out_i.append(union)
        out_d.append(d)
        cols.append(js[0])
    return out_n, out_i, out_d, w[:, cols]


def _warn(diagnostics: list | None, message: str, code: str) -> None:
    d = Diagnostic(message, severity="warning", code=code)
    if diagnostics is None:
        warnings.warn(str(d), stacklevel=3)
    else:
        diagnostics.append(d)


def _json_safe(meta: dict) -> dict:
    return {str(k): v for k, v in meta.items() if isinstance(v, (str, int, float, bool))}


def build(animation: Any, *, audio: Any = None, bake: bool = False, max_targets: int | None = None,
          progress: Progress | None = None, diagnostics: list | None = None, relative_to: Path | None = None,
          meters_per_unit: float | None = None, coord_targets: dict[int, tuple] | None = None,
          normals: bool = False, extra_meta: dict | None = None) -> tuple[Any, list]:
    """The pygltflib ``GLTF2`` document and its binary buffer for ``animation`` (see the module docs), the
    buffer as a list of 4-byte aligned pieces (bytes / uint8 arrays) to be written in order.

    ``coord_targets`` (the web profile, :mod:`mpeg4fa.web.profile`): coord index -> ``(names, indices,
    deltas, weights, normal_indices, normal_deltas)`` used instead of the exact targets of that Coordinate
    (weights (T, K) may be negative; the normal lists may be None).  ``normals``: write smooth vertex normals
    (``NORMAL``) of each mesh's neutral geometry (without them viewers shade flat, which follows the morphs
    exactly).  ``extra_meta``: merged into ``extras.mpeg4fa``."""
    try:
        import pygltflib as G
    except ImportError:  # pragma: no cover
        raise MissingDependencyError("glTF export needs pygltflib: pip install pygltflib") from None
    animation = without_missing_exact(animation)
    check_animation(animation, points=True if bake else [m for m, x in enumerate(animation.meshes) if x.coord < 0])
    if max_targets is not None and max_targets < 0:
        raise ExportError(f"max_targets = {max_targets} must be >= 0")
    audio_info = read_audio(audio)
    anim = animation
    n_frames = anim.n_frames
    blob = _Blob()
    if meters_per_unit is not None and not (np.isfinite(meters_per_unit) and meters_per_unit > 0):
        raise ExportError(f"meters_per_unit = {meters_per_unit} must be a positive number")
    nodes: list[Any] = [G.Node(name="Face", children=[],
                               scale=None if meters_per_unit is None else [float(meters_per_unit)] * 3)]
    meshes: list[Any] = []
    materials: list[Any] = []
    samplers: list[Any] = []
    channels: list[Any] = []
    times = np.asarray(anim.times, np.float32)
    t_acc: int | None = None

    def time_accessor() -> int:
        nonlocal t_acc
        if t_acc is None:
            t_acc = blob.accessor(times, "SCALAR", minmax=True, name="time")
        return t_acc

    def channel(node: int, path: str, values: np.ndarray, kind: str) -> None:
        out = blob.accessor(np.asarray(values, np.float32), kind, name=f"{nodes[node].name}.{path}")
        samplers.append(G.AnimationSampler(input=time_accessor(), output=out, interpolation="LINEAR"))
        channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                           target=G.AnimationChannelTarget(node=node, path=path)))

    def add_node(node: Any, parent: int) -> int:
        nodes.append(node)
        nodes[parent].children.append(len(nodes) - 1)
        return len(nodes) - 1

    def moving(a: np.ndarray) -> bool:
        return a.shape[0] > 1 and bool(np.any(a != a[:1]))

    # 1. Transforms: node A (t + c, R·SR, s) and, when needed, child B (SR⁻¹, −SR⁻¹·c).
    attach: dict[int, int] = {-1: 0}
    tr_names = unique_names([tr.name for tr in anim.transforms], "transform")
    if not bake:
        for i, tr in enumerate(anim.transforms):
            c = np.asarray(tr.center, np.float64).reshape(3)
            sr = axis_angle_to_quat(np.asarray(tr.scale_orientation, np.float64).reshape(4))
            trans = np.asarray(tr.translation, np.float64) + c
            rot = quat_continuous(quat_normalize(quat_mul(quat_normalize(tr.rotation), sr[None])))
            scale = np.asarray(tr.scale, np.float64)
            a = add_node(G.Node(name=tr_names[i], translation=np.asarray(trans[0], np.float32).tolist(),
                                rotation=np.asarray(rot[0], np.float32).tolist(),
                                scale=np.asarray(scale[0], np.float32).tolist(), children=[]),
                         attach[tr.parent])
            for path, vals, kind in (("translation", trans, "VEC3"), ("rotation", rot, "VEC4"),
                                     ("scale", scale, "VEC3")):
                if moving(vals):
                    channel(a, path, vals, kind)
            if np.any(c != 0) or abs(sr[3]) < 1.0:
                inv = quat_conj(sr)
                r_inv = quat_to_matrix(inv)
                b = add_node(G.Node(name=tr_names[i] + "_pivot", rotation=np.asarray(inv, np.float32).tolist(),
                                    translation=np.asarray(-(r_inv @ c), np.float32).tolist(), children=[]), a)
                attach[i] = b
            else:
                attach[i] = a

    # 2. Decide per mesh instance: exact morph form or baked.
    inst_names = unique_names([m.name for m in anim.meshes])
    coord_cache: dict[int, tuple] = {}
    baked: list[bool] = []
    for m, mesh in enumerate(anim.meshes):
        if bake or mesh.coord < 0:
            rigid = bake or local_is_static(anim, m)
            if not rigid:
                _warn(diagnostics, f"mesh {m} {mesh.name!r}: no exact morph form (decoded without it) and its "
                      "local points move; baked (per-frame targets)", "gltf-no-exact-form")
            baked.append(not rigid or bake)
            continue
        if coord_targets is not None and mesh.coord in coord_targets and mesh.coord not in coord_cache:
            coord_cache[mesh.coord] = tuple(coord_targets[mesh.coord][:4])
        if mesh.coord not in coord_cache:
            names: list[str] | None
            names, idx, dls, w = exact_targets(anim.coords[mesh.coord], np.float32)
            if max_targets is not None and len(names) > max_targets:
                n_all = len(names)
                used = [j for j in range(n_all) if np.any(w[:, j] > 0)]
                names, idx, dls = [names[j] for j in used], [idx[j] for j in used], [dls[j] for j in used]
                w = w[:, used]
                if len(names) > max_targets:
                    names, idx, dls, w = merge_equal_weights(names, idx, dls, w)
                if len(names) <= max_targets:
                    _warn(diagnostics, f"coord {mesh.coord}: {n_all} morph targets reduced to {len(names)} "
                          f"(unused dropped, equal weight tracks merged; max_targets = {max_targets})",
                          "gltf-targets-reduced")
                else:
                    _warn(diagnostics, f"coord {mesh.coord}: {len(names)} moving morph targets exceed max_targets "
                          f"= {max_targets}; its meshes are baked (per-frame targets, at most 2 active)",
                          "gltf-bake-fallback")
                    names = None
            coord_cache[mesh.coord] = (names, idx, dls, w)
        baked.append(coord_cache[mesh.coord][0] is None)
        if baked[-1]:
            check_animation(anim, points=[m])

    # 3. Meshes.
    mat_index: dict[tuple, int] = {}
    shared_pos: dict[int, tuple[int, list[dict], int | None]] = {}   # coord -> POSITION, targets, NORMAL
    mesh_key: dict[tuple, int] = {}
    weights_acc: dict[int, int] = {}

    def material(mesh: Any) -> int:
        rgb = mesh_color(mesh)
        if rgb not in mat_index:
            materials.append(G.Material(name=f"color_{len(materials)}", doubleSided=True,
                                        pbrMetallicRoughness=G.PbrMetallicRoughness(
                                            baseColorFactor=[*rgb, 1.0], metallicFactor=0.0, roughnessFactor=0.8)))
            mat_index[rgb] = len(materials) - 1
        return mat_index[rgb]

    def attributes(mesh: Any, pos: int, normal: int | None = None) -> Any:
        attrs = G.Attributes(POSITION=pos, NORMAL=normal)
        if mesh.texcoords is not None:
            uv = np.asarray(mesh.texcoords, np.float32).copy()
            uv[:, 1] = 1.0 - uv[:, 1]                        # VRML t up → glTF v down
            attrs.TEXCOORD_0 = blob.accessor(uv, "VEC2", ARRAY_BUFFER)
        if mesh.vertex_colors is not None:
            attrs.COLOR_0 = blob.accessor(np.clip(np.asarray(mesh.vertex_colors, np.float32), 0, 1), "VEC3",
                                          ARRAY_BUFFER)
        return attrs

    def indices(mesh: Any) -> int:
        f = np.asarray(mesh.faces, np.uint32).ravel()
        return blob.accessor(f, "SCALAR", ELEMENT_ARRAY_BUFFER, component=UINT)

    for m in iterate(range(len(anim.meshes)), len(anim.meshes), "glTF meshes", progress):
        mesh = anim.meshes[m]
        n = mesh.points.shape[1]
        if baked[m]:
            base = np.asarray(mesh.points[0], np.float32)
            pos = blob.accessor(base, "VEC3", ARRAY_BUFFER, minmax=True, name=f"{inst_names[m]}.POSITION")
            targets = []
            for t in range(1, n_frames):
                d = np.asarray(mesh.points[t], np.float32) - base
                moved = np.flatnonzero(np.any(d != 0, axis=1))
                targets.append({"POSITION": blob.target(n, moved, d[moved])})
            prim = G.Primitive(indices=indices(mesh), attributes=attributes(mesh, pos), material=material(mesh),
                               targets=targets or None)
            meshes.append(G.Mesh(name=inst_names[m], primitives=[prim], weights=[0.0] * len(targets) or None,
                                 extras={"targetNames": [f"frame_{int(f)}" for f in anim.frame_numbers[1:]]}
                                 if targets else {}))
            node = add_node(G.Node(name=inst_names[m], mesh=len(meshes) - 1, extras={"mesh_instance": m}), 0)
            if targets:
                k = len(targets)
                hot = np.arange(1, n_frames) * k + np.arange(k)          # frame t → target t-1
                out_n = n_frames * k
                if 2 * k < out_n:
                    out = blob.sparse(out_n, "SCALAR", hot, np.ones(k, np.float32), f"{inst_names[m]}.weights")
                else:
                    dense = np.zeros(out_n, np.float32)
                    dense[hot] = 1.0
                    out = blob.accessor(dense, "SCALAR", name=f"{inst_names[m]}.weights")
                samplers.append(G.AnimationSampler(input=time_accessor(), output=out, interpolation="LINEAR"))
                channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                                   target=G.AnimationChannelTarget(node=node, path="weights")))
            continue
        parent = attach.get(mesh.transform, 0)
        if mesh.coord < 0:
            loc0 = local_points(anim, m, slice(0, 1))[0]
            pos = blob.accessor(np.asarray(loc0, np.float32), "VEC3", ARRAY_BUFFER, minmax=True,
                                name=f"{inst_names[m]}.POSITION")
            nrm = (blob.accessor(_normals(loc0, mesh.faces), "VEC3", ARRAY_BUFFER, name=f"{inst_names[m]}.NORMAL")
                   if normals else None)
            prim = G.Primitive(indices=indices(mesh), attributes=attributes(mesh, pos, nrm), material=material(mesh))
            meshes.append(G.Mesh(name=inst_names[m], primitives=[prim]))
            add_node(G.Node(name=inst_names[m], mesh=len(meshes) - 1, extras={"mesh_instance": m}), parent)
            continue
        names, idx, dls, w = coord_cache[mesh.coord]
        if mesh.coord not in shared_pos:
            neutral = np.asarray(anim.coords[mesh.coord].neutral, np.float32)
            pos = blob.accessor(neutral, "VEC3", ARRAY_BUFFER, minmax=True, name=f"coord{mesh.coord}.POSITION")
            tgs: list[dict] = [{"POSITION": a} for a in blob.targets(n, idx, dls, names)]
            nrm = None
            if normals:
                faces = np.concatenate([x.faces for x in anim.meshes if x.coord == mesh.coord])
                nrm = blob.accessor(_normals(neutral, faces), "VEC3", ARRAY_BUFFER, name=f"coord{mesh.coord}.NORMAL")
                extra = (coord_targets or {}).get(mesh.coord)
                if extra is not None and len(extra) > 5 and extra[5] is not None:
                    for tg, acc in zip(tgs, blob.targets(n, extra[4], extra[5], [f"{x}.NORMAL" for x in names])):
                        tg["NORMAL"] = acc
            shared_pos[mesh.coord] = (pos, tgs, nrm)
        pos, tgs, nrm = shared_pos[mesh.coord]
        key = (mesh.coord, np.asarray(mesh.faces).tobytes(), mesh_color(mesh),
               None if mesh.texcoords is None else np.asarray(mesh.texcoords).tobytes(),
               None if mesh.vertex_colors is None else np.asarray(mesh.vertex_colors).tobytes())
        if key not in mesh_key:
            prim = G.Primitive(indices=indices(mesh), attributes=attributes(mesh, pos, nrm),
                               material=material(mesh), targets=tgs or None)
            meshes.append(G.Mesh(name=inst_names[m], primitives=[prim], weights=[0.0] * len(tgs) or None,
                                 extras={"targetNames": list(names)} if names else {}))
            mesh_key[key] = len(meshes) - 1
        node = add_node(G.Node(name=inst_names[m], mesh=mesh_key[key], extras={"mesh_instance": m}), parent)
        if names and n_frames > 0:
            if mesh.coord not in weights_acc:
                weights_acc[mesh.coord] = blob.accessor(np.ascontiguousarray(w, np.float32).reshape(-1), "SCALAR",
                                                        name=f"coord{mesh.coord}.weights")
            samplers.append(G.AnimationSampler(input=time_accessor(), output=weights_acc[mesh.coord],
                                               interpolation="LINEAR"))
            channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                               target=G.AnimationChannelTarget(node=node, path="weights")))

    # 4. Document.
    extras: dict[str, Any] = {"mpeg4fa": {
        "version": __version__, "fps": float(anim.fps), "form": "bake" if bake else "exact",
        "meters_per_unit": meters_per_unit,
        "first_frame": int(anim.frame_numbers[0]) if n_frames else 0, "frames": n_frames,
        "meta": _json_safe(anim.meta), **(extra_meta or {})}}
    if audio_info is not None:
        extras["audio"] = audio_info.as_dict(relative_to)
    animations = []
    if channels:
        animations.append(G.Animation(name="fap", samplers=samplers, channels=channels,
                                      extras={"fps": float(anim.fps)}))
    size = blob.size
    gl = G.GLTF2(asset=G.Asset(generator=f"mpeg4fa {__version__} (pygltflib)"), scene=0,
                 scenes=[G.Scene(name="scene", nodes=[0])], nodes=nodes, meshes=meshes, materials=materials,
                 animations=animations, accessors=blob.accessors, bufferViews=blob.views,
                 buffers=[G.Buffer(byteLength=size)] if size else [], extras=extras)
    return gl, blob.parts


def _normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(N, 3) float32 unit area-weighted vertex normals (+z where a vertex has no triangle)."""
    from ..render.camera import vertex_normals

    nrm = np.asarray(vertex_normals(np.asarray(points, np.float64), np.asarray(faces)), np.float32)
    bad = ~np.isfinite(nrm).all(axis=1) | (np.linalg.norm(nrm, axis=1) < 0.5)
    nrm[bad] = (0.0, 0.0, 1.0)
    return nrm


def to_dict(obj: Any) -> Any:
    """pygltflib objects → plain JSON data, leaving out None and empty lists/dicts (what pygltflib's own
    ``to_json`` does, without its deep copies: ~10× faster on documents with hundreds of accessors)."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            v = to_dict(getattr(obj, f.name))
            if v is None or (isinstance(v, (list, dict)) and not v):
                continue
            out[f.name] = v
        return out
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if hasattr(obj, "__dict__"):                                # pygltflib.Attributes (a plain class)
        return {k: to_dict(v) for k, v in vars(obj).items() if v is not None and not k.startswith("_")}
    return obj


def write_glb(fh: Any, doc: dict, parts: list) -> None:
    """The GLB container (glTF 2.0 §4.4): 12-byte header, JSON chunk (space padded), BIN chunk (zero padded),
    the buffer pieces written in order without joining them."""
    js = json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    js += b" " * (-len(js) % 4)
    size = sum(len(p) if isinstance(p, bytes) else p.nbytes for p in parts)
    pad = bytes(-size % 4)
    total = 12 + 8 + len(js) + (8 + size + len(pad) if size else 0)
    fh.write(struct.pack("<4sII", b"glTF", 2, total))
    fh.write(struct.pack("<II", len(js), 0x4E4F534A))
    fh.write(js)
    if size:
        fh.write(struct.pack("<II", size + len(pad), 0x004E4942))
        small: list = []                     # runs of small pieces (most morph targets) go out in one write
        for p in parts:
            if len(p) < 65536:
                small.append(p)
                continue
            if small:
                fh.write(b"".join(small))
                small = []
            fh.write(p)
        small.append(pad)
        fh.write(b"".join(small))


def write(animation: Any, path: Path, *, audio: Any = None, bake: bool = False, max_targets: int | None = None,
          progress: Progress | None = None, diagnostics: list | None = None, meters_per_unit: float | None = None,
          coord_targets: dict[int, tuple] | None = None, normals: bool = False, extra_meta: dict | None = None,
          **_: Any) -> list[Path]:
    """Write ``animation`` to ``path`` (``.glb`` binary, anything else JSON with an embedded buffer).

    Options: ``audio`` (WAV path recorded in extras), ``bake`` (per-frame targets), ``max_targets`` (limit per
    mesh: unused targets dropped, else baked), ``progress`` (see ``_common.Progress``), ``diagnostics`` (list
    collecting :class:`Diagnostic`; default: ``warnings.warn``), ``meters_per_unit`` (scale of the root node
    ``Face``; default none: model units are read as metres), ``coord_targets``/``normals``/``extra_meta``
    (see :func:`build`).  Returns ``[path]``.
    """
    path = Path(path)
    gl, parts = build(animation, audio=audio, bake=bake, max_targets=max_targets, progress=progress,
                      diagnostics=diagnostics, relative_to=path.parent, meters_per_unit=meters_per_unit,
                      coord_targets=coord_targets, normals=normals, extra_meta=extra_meta)
    binary = path.suffix.lower() == ".glb"
    if not binary and gl.buffers:
        data = b"".join(p if isinstance(p, bytes) else p.tobytes() for p in parts)
        gl.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(data).decode("ascii")
    acc, views = gl.accessors, gl.bufferViews                  # already plain JSON: not walked again
    gl.accessors, gl.bufferViews = [], []
    try:
        doc = to_dict(gl)
    finally:
        gl.accessors, gl.bufferViews = acc, views
    if acc:
        doc["accessors"], doc["bufferViews"] = acc, views
    with atomic_path(path) as tmp:
        if binary:
            with open(tmp, "wb") as fh:
                write_glb(fh, doc, parts)
        else:
            tmp.write_text(json.dumps(doc, indent=1, ensure_ascii=False), encoding="utf-8")
    return [path]
