"""glTF with a named rig (issue 24): a face model with exactly the rig's morph targets (52 ARKit names), each
baked from the model's FaceDefTables at that shape's FAP combination, plus the weight animation
(:func:`write_rig_glb`); and a weight animation added to someone else's GLB whose morph targets carry ARKit or
Oculus viseme names, its meshes untouched (:func:`animate_onto`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from .._io import atomic_path
from ..errors import Diagnostic, ExportError, ParseError
from ..export.gltf import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, UINT, _Blob, to_dict, write_glb
from .capture import Curves
from .mapping import Rig


def shape_deltas(model: Any, rig: Rig) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per mesh instance its neutral Face-frame points (N, 3) float32 and the shapes' displacements
    (S, N, 3) float32: ``model.deform(shape's FAPs) − model.deform({})`` (FaceDefTables, D3–D4)."""
    base = [np.asarray(p, np.float32) for p in model.deform({})]
    deltas = [np.zeros((len(rig.shapes),) + b.shape, np.float32) for b in base]
    for s in range(len(rig.shapes)):
        row = rig.matrix[s]
        faps = {j + 1: float(row[j]) for j in np.flatnonzero(row)}
        if not faps:
            continue
        pts = model.deform(faps)
        for m, p in enumerate(pts):
            deltas[m][s] = np.asarray(p, np.float32) - base[m]
    return base, deltas


def _kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation quaternion (x, y, z, w) and translation t with R a + t ≈ b for point sets (N, 3)."""
    from scipy.spatial.transform import Rotation

    ca, cb = a.mean(0), b.mean(0)
    r, _ = Rotation.align_vectors(b - cb, a - ca)
    return r.as_quat(), cb - r.apply(ca)


def head_track(model: Any, faps: np.ndarray, frame_numbers: np.ndarray, fps: float) -> np.ndarray | None:
    """(T, 7) quaternion (x, y, z, w) + translation of the whole head per frame from head_pitch/yaw/roll
    (FAPs 48–50), or None when they are 0.  The model's own head rotation is decoded and fitted rigidly to the
    mesh that follows it most rigidly (the teeth or the eyes of a model whose neck skin blends, D4 + D3)."""
    head = np.asarray(faps[:, 47:50], np.float64)
    if not np.any(head):
        return None
    import mpeg4fa
    from ..fap.stream import FapStream

    u, inv = np.unique(head, axis=0, return_inverse=True)
    st = FapStream.empty(len(u), fps=fps)
    st.mask[:, 47:50] = True
    st.values[:, 47:50] = u
    anim = mpeg4fa.decode(model, st, exact=False)
    pts = [np.asarray(m.points, np.float64) for m in anim.meshes]
    far = int(np.argmax(np.abs(u).sum(axis=1)))
    best, best_res = 0, np.inf
    for m, p in enumerate(pts):
        size = float(np.ptp(p[0], axis=0).max()) if len(p[0]) >= 3 else 0.0
        if size <= 0:
            continue
        q, t = _kabsch(p[0], p[far])
        from scipy.spatial.transform import Rotation

        res = float(np.abs(Rotation.from_quat(q).apply(p[0]) + t - p[far]).max()) / size
        if res < best_res:
            best, best_res = m, res
    rows = [np.concatenate(_kabsch(pts[best][0], pts[best][k])) for k in range(len(u))]
    track = np.asarray(rows)[np.asarray(inv).reshape(-1)]
    for k in range(1, len(track)):                       # one hemisphere: slerp takes the short way
        if np.dot(track[k, :4], track[k - 1, :4]) < 0:
            track[k, :4] *= -1
    return track


def write_rig_glb(model: Any, rig: Rig, curves: Curves, path: str | Path, *, head: np.ndarray | None = None,
                  meters_per_unit: float | None = None) -> list[Path]:
    """Write ``model`` as a GLB whose deforming meshes carry exactly the rig's morph targets (names in
    ``mesh.extras.targetNames``, one per shape, in the rig's order) animated by ``curves`` (T, S) weights;
    ``head`` (T, 7) animates node ``Head`` (rotation, translation).  Returns ``[path]``."""
    import pygltflib as G

    from ..export._common import mesh_color

    path = Path(path)
    if path.suffix.lower() != ".glb":
        raise ExportError(f"{path}: --rig writes a .glb file")
    if curves.n_frames == 0:
        raise ExportError(f"{path}: the stream has no frames")
    base, deltas = shape_deltas(model, rig)
    blob = _Blob()
    nodes: list[Any] = [G.Node(name="Face", children=[1],
                               scale=None if meters_per_unit is None else [float(meters_per_unit)] * 3),
                        G.Node(name="Head", children=[])]
    meshes: list = []
    materials: list = []
    samplers: list = []
    channels: list = []
    mats: dict[tuple, int] = {}
    times = np.asarray(curves.times, np.float32)
    t_acc = blob.accessor(times, "SCALAR", minmax=True, name="time")
    w = np.ascontiguousarray(np.clip(curves.weights, 0, 1), np.float32).reshape(-1)
    w_acc = None
    for m, mesh in enumerate(model.meshes):
        rgb = mesh_color(mesh)
        if rgb not in mats:
            materials.append(G.Material(name=f"color_{len(materials)}", doubleSided=True,
                                        pbrMetallicRoughness=G.PbrMetallicRoughness(
                                            baseColorFactor=[*rgb, 1.0], metallicFactor=0.0, roughnessFactor=0.8)))
            mats[rgb] = len(materials) - 1
        n = len(base[m])
        attrs = G.Attributes(POSITION=blob.accessor(base[m], "VEC3", ARRAY_BUFFER, minmax=True,
                                                    name=f"{mesh.name}.POSITION"))
        if mesh.vertex_colors is not None:
            attrs.COLOR_0 = blob.accessor(np.clip(np.asarray(mesh.vertex_colors, np.float32), 0, 1), "VEC3",
                                          ARRAY_BUFFER)
        idx = blob.accessor(np.asarray(mesh.faces, np.uint32).ravel(), "SCALAR", ELEMENT_ARRAY_BUFFER,
                            component=UINT)
        moves = bool(np.any(deltas[m]))
        targets = None
        if moves:
            targets = []
            for s, name in enumerate(rig.shapes):
                d = deltas[m][s]
                moved = np.flatnonzero(np.any(d != 0, axis=1))
                targets.append({"POSITION": blob.target(n, moved, d[moved], name=f"{mesh.name}.{name}")})
        prim = G.Primitive(indices=idx, attributes=attrs, material=mats[rgb], targets=targets)
        meshes.append(G.Mesh(name=mesh.name or f"mesh{m}", primitives=[prim],
                             weights=[0.0] * len(rig.shapes) if moves else None,
                             extras={"targetNames": list(rig.shapes)} if moves else {}))
        nodes.append(G.Node(name=mesh.name or f"mesh{m}", mesh=len(meshes) - 1))
        nodes[1].children.append(len(nodes) - 1)
        if moves:
            if w_acc is None:
                w_acc = blob.accessor(w, "SCALAR", name=f"{rig.name}.weights")
            samplers.append(G.AnimationSampler(input=t_acc, output=w_acc, interpolation="LINEAR"))
            channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                               target=G.AnimationChannelTarget(node=len(nodes) - 1, path="weights")))
    if head is not None:
        for path_, vals, kind in (("rotation", head[:, :4], "VEC4"), ("translation", head[:, 4:], "VEC3")):
            out = blob.accessor(np.ascontiguousarray(vals, np.float32), kind, name=f"Head.{path_}")
            samplers.append(G.AnimationSampler(input=t_acc, output=out, interpolation="LINEAR"))
            channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                               target=G.AnimationChannelTarget(node=1, path=path_)))
    fps = float(1.0 / np.median(np.diff(curves.times))) if curves.n_frames > 1 else 0.0
    gl = G.GLTF2(asset=G.Asset(generator=f"mpeg4fa {__version__} (rigs)"), scene=0,
                 scenes=[G.Scene(name="scene", nodes=[0])], nodes=nodes, meshes=meshes, materials=materials,
                 animations=[G.Animation(name=rig.name, samplers=samplers, channels=channels)] if channels else [],
                 buffers=[G.Buffer(byteLength=blob.size)],
                 extras={"mpeg4fa": {"version": __version__, "rig": rig.name, "fps": fps,
                                     "meters_per_unit": meters_per_unit}})
    gl.accessors, gl.bufferViews = [], []
    doc = to_dict(gl)
    doc["accessors"], doc["bufferViews"] = blob.accessors, blob.views
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            write_glb(fh, doc, blob.parts)
    return [path]


def _target_names(mesh: Any) -> list[str] | None:
    for holder in [mesh] + list(mesh.primitives or []):
        ex = getattr(holder, "extras", None)
        if isinstance(ex, dict) and isinstance(ex.get("targetNames"), list):
            return [str(n) for n in ex["targetNames"]]
    return None


def onto_report(gl: Any, rigs: list[Rig]) -> tuple[Rig | None, dict[int, list[int]], list[str], list[str]]:
    """Which rig the GLB's morph-target names follow: (rig, {mesh: target -> shape index or -1}, names of
    the rig found in no mesh, target names that are no shape of the rig)."""
    best = None
    for rig in rigs:
        lookup = {alias: s for s in range(len(rig.shapes)) for alias in rig.morph_names(s)}
        per_mesh: dict[int, list[int]] = {}
        found: set[int] = set()
        other: list[str] = []
        for mi, mesh in enumerate(gl.meshes or []):
            names = _target_names(mesh)
            if not names:
                continue
            cols = [lookup.get(n, -1) for n in names]
            if any(c >= 0 for c in cols):
                per_mesh[mi] = cols
                found.update(c for c in cols if c >= 0)
                other += [n for n, c in zip(names, cols) if c < 0]
        score = len(found)
        if best is None or score > best[0]:
            missing = [rig.shapes[s] for s in range(len(rig.shapes)) if s not in found
                       and (rig.name != "oculus" or s > 0)]
            best = (score, rig, per_mesh, missing, sorted(set(other)))
    assert best is not None
    if best[0] == 0:
        return None, {}, [], []
    return best[1], best[2], best[3], best[4]


def animate_onto(avatar: str | Path, curves_by_rig: dict[str, Curves], rigs: list[Rig], output: str | Path,
                 diagnostics: list[Diagnostic] | None = None) -> dict[str, Any]:
    """Add a weight animation to the GLB ``avatar`` for every node whose mesh has morph targets named after
    one of ``rigs`` (the rig with the most names found); other targets keep weight 0.  Meshes, their
    accessors and existing animations are left as they are; the new data is appended to the binary chunk.
    Names of the rig the avatar lacks are reported in ``diagnostics`` (a warning), not refused."""
    import pygltflib as G

    src = str(avatar)
    try:
        gl = G.GLTF2().load_binary(src) if src.lower().endswith(".glb") else None
    except Exception as exc:  # pygltflib raises many kinds on a broken file
        raise ParseError(f"not a readable GLB: {exc}", source=src) from None
    if gl is None:
        raise ParseError("--onto takes a binary glTF (.glb)", source=src)
    rig, per_mesh, missing, other = onto_report(gl, rigs)
    if rig is None:
        raise ParseError("no morph target of this GLB has an ARKit or Oculus viseme name "
                         "(mesh.extras.targetNames)", source=src)
    curves = curves_by_rig[rig.name]
    if missing and diagnostics is not None:
        diagnostics.append(Diagnostic(f"the avatar has {len(rig.shapes) - len(missing) - (rig.name == 'oculus')} of "
                                      f"the {rig.name} shapes; not animated: {' '.join(missing)}", src,
                                      severity="warning", code="rigs-subset"))
    blob = bytearray(gl.binary_blob() or b"")

    def add(data: np.ndarray, kind: str, minmax: bool = False) -> int:
        blob.extend(bytes(-len(blob) % 4))
        raw = np.ascontiguousarray(data, np.float32)
        gl.bufferViews.append(G.BufferView(buffer=0, byteOffset=len(blob), byteLength=raw.nbytes))
        blob.extend(raw.tobytes())
        acc = G.Accessor(bufferView=len(gl.bufferViews) - 1, componentType=G.FLOAT, count=len(raw), type=kind)
        if minmax:
            acc.min, acc.max = [float(raw.min())], [float(raw.max())]
        gl.accessors.append(acc)
        return len(gl.accessors) - 1

    t_acc = add(np.asarray(curves.times, np.float32), "SCALAR", minmax=True)
    samplers, channels, animated = [], [], []
    outputs: dict[int, int] = {}
    for ni, node in enumerate(gl.nodes or []):
        if node.mesh is None or node.mesh not in per_mesh:
            continue
        if node.mesh not in outputs:
            cols = per_mesh[node.mesh]
            w = np.zeros((curves.n_frames, len(cols)), np.float32)
            for j, s in enumerate(cols):
                if s >= 0:
                    w[:, j] = np.clip(curves.weights[:, s], 0, 1)
            outputs[node.mesh] = add(w.reshape(-1), "SCALAR")
        samplers.append(G.AnimationSampler(input=t_acc, output=outputs[node.mesh], interpolation="LINEAR"))
        channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                           target=G.AnimationChannelTarget(node=ni, path="weights")))
        animated.append(node.name or f"node{ni}")
    gl.animations = list(gl.animations or []) + [G.Animation(name=f"mpeg4fa-{rig.name}", samplers=samplers,
                                                             channels=channels)]
    if not gl.buffers:
        gl.buffers = [G.Buffer(byteLength=0)]
    blob.extend(bytes(-len(blob) % 4))
    gl.buffers[0].byteLength = len(blob)
    gl.set_binary_blob(bytes(blob))
    with atomic_path(output) as tmp:
        gl.save_binary(str(tmp))
    return {"rig": rig.name, "nodes": animated, "meshes": sorted(per_mesh), "missing": missing,
            "other_targets": other, "frames": curves.n_frames}
