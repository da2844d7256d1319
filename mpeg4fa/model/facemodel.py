"""``FaceModel``: a Face node's meshes, Transforms, feature points, FAPU and compiled FaceDefTables.

Built once from a :class:`~mpeg4fa.scene.nodes.Scene` (``FaceModel.from_scene``) and decoded many times
(``mpeg4fa.decode``, ``FaceModel.deform``).  Decisions implemented here: D1 (FAPU), D2 (FaceDefMesh layout),
D4 (FaceDefTransform targets), D5 (table keys), D8 (FIT), D9 (scene graph, output frame), D12 (feature
points), D13 (several tables per key).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import spec
from ..errors import Diagnostic, LimitError, ValidationError
from ..limits import POINT_BYTES, TARGET_BYTES, Limits, default_limits
from ..scene.nodes import Node, Scene
from . import _budget, _frozen
from . import fapu as _fapu
from . import tables as _tab
from ._geometry import axis_angle_to_quat, compose, trs_affine

GROUPING = {"Group", "Transform", "Anchor", "Billboard", "Collision"}


@dataclass(eq=False)
class TransformInfo:
    """One Transform node *instance* of the faceSceneGraph (a USE'd Transform appears once per place).

    parent: index of the enclosing Transform instance (−1: the Face frame).  Neutral fields: translation
    (3,), rotation (4,) axis-angle, scale (3,), center (3,), scale_orientation (4,).
    """

    name: str
    node: Node
    parent: int
    translation: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray
    center: np.ndarray
    scale_orientation: np.ndarray

    @property
    def rotation_quat(self) -> np.ndarray:
        return axis_angle_to_quat(self.rotation[:3], float(self.rotation[3]))

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """Neutral (3, 3) linear part and (3,) offset of T·C·R·SR·S·SR⁻¹·C⁻¹."""
        return trs_affine(self.translation, self.rotation_quat, self.scale, self.center, self.scale_orientation)


@dataclass(eq=False)
class CoordInfo:
    """One Coordinate node (shared by the IndexedFaceSets that USE it): neutral (N, 3) float64 local points."""

    node: Node
    neutral: np.ndarray


@dataclass(eq=False)
class MeshInstance:
    """One IndexedFaceSet instance in depth-first document order (D9).

    chain: Transform instance indices from the outermost to the innermost enclosing Transform.
    faces: (F, 3) int32 fan-triangulated polygons.  coord: index into ``FaceModel.coords``.
    """

    name: str
    node: Node
    shape: Node | None
    coord: int
    chain: tuple[int, ...]
    faces: np.ndarray
    color: np.ndarray | None = None
    vertex_colors: np.ndarray | None = None
    texcoords: np.ndarray | None = None
    #: (N, 3) float64 neutral points in the IndexedFaceSet's local frame (the Coordinate's, shared)
    neutral: np.ndarray | None = None

    @property
    def transform(self) -> int:
        return self.chain[-1] if self.chain else -1


def _vec(node: Node, name: str, default: tuple[float, ...]) -> np.ndarray:
    v = node.fields.get(name)
    if v is None:
        return np.asarray(default, dtype=np.float64)
    a = np.asarray(v, dtype=np.float64).copy()
    if not np.all(np.isfinite(a)):
        pos = node.where(name)
        raise ValidationError(f"{node.type}.{name} holds a non-finite number (D10)",
                              pos.source if pos else None, pos.line if pos else None, pos.col if pos else None)
    return a


def _pos_err(node: Node, name: str, msg: str, source: str) -> ValidationError:
    pos = node.where(name)
    if pos is None:
        return ValidationError(msg, source)
    return ValidationError(msg, pos.source, pos.line, pos.col)


def triangulate(node: Node, n_points: int, source: str) -> tuple[np.ndarray, int]:
    """(F, 3) int32 fan triangles of an IndexedFaceSet's coordIndex (ccw FALSE flips them to ccw), and the
    number of polygons with fewer than 3 vertices that give no triangle."""
    ci = np.asarray(node.fields.get("coordIndex", np.zeros(0, np.int64)), dtype=np.int64).ravel()
    bad = np.nonzero((ci < -1) | (ci >= n_points))[0]
    if bad.size:
        i = int(bad[0])
        raise _pos_err(node, "coordIndex", f"coordIndex item {i + 1} = {int(ci[i])} is outside "
                       f"0..{n_points - 1}", source)
    # vectorised fan triangulation, in polygon order: polygon k spans ci[start_k:end_k] (between the -1s)
    ends = np.concatenate([np.flatnonzero(ci == -1), [ci.shape[0]]])
    starts = np.concatenate([[0], ends[:-1] + 1])
    sizes = ends - starts
    degenerate = int(np.count_nonzero((sizes > 0) & (sizes < 3)))
    keep = sizes >= 3
    n_tri = sizes[keep] - 2
    first = np.repeat(starts[keep], n_tri)
    local = np.arange(int(n_tri.sum())) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    faces = np.stack([ci[first], ci[first + 1 + local], ci[first + 2 + local]], axis=1).astype(np.int32)
    if node.fields.get("ccw", True) is False:
        faces = faces[:, ::-1].copy()
    return faces, degenerate


def _per_vertex(values: np.ndarray, index: np.ndarray, coord_index: np.ndarray, n: int) -> np.ndarray | None:
    """Per-vertex attribute from a per-corner index (texCoordIndex/colorIndex), or None if a vertex has two
    different values (per-corner data the exact form cannot carry)."""
    if index.size == 0:
        return values[:n].astype(np.float32) if values.shape[0] >= n else None
    if index.shape != coord_index.shape:
        return None
    mask = coord_index >= 0
    if np.any((index[mask] < 0) | (index[mask] >= values.shape[0])):
        return None
    v_idx = np.full(n, -1, np.int64)
    ci, ti = coord_index[mask], index[mask]
    v_idx[ci] = ti
    if not np.array_equal(v_idx[ci], ti) and not np.allclose(values[v_idx[ci]], values[ti]):
        return None
    out = np.zeros((n, values.shape[1]), np.float32)
    used = v_idx >= 0
    out[used] = values[v_idx[used]]
    return out


def mesh_target(fdm: Node, source: str) -> Node:
    """The IndexedFaceSet whose coord points a FaceDefMesh moves (D2, D18 rule 2): ``faceSceneGraphNode`` is
    (a) that IndexedFaceSet or (b) a Shape whose geometry is it (the BIFS-typed form); both decode alike.
    ValidationError at the field otherwise, or when the IndexedFaceSet has no coord."""
    target = fdm.fields.get("faceSceneGraphNode")
    ifs = target
    if target is not None and target.type == "Shape":
        ifs = target.fields.get("geometry")
        if ifs is None or ifs.type != "IndexedFaceSet":
            what = "no geometry" if ifs is None else f"a {ifs.type} geometry"
            raise _pos_err(fdm, "faceSceneGraphNode", f"FaceDefMesh.faceSceneGraphNode is a Shape with {what}; "
                           "it must be a Shape whose geometry is an IndexedFaceSet, or that IndexedFaceSet "
                           "(D2, D18)", source)
    elif target is None or target.type != "IndexedFaceSet":
        what = "NULL" if target is None else f"a {target.type}"
        raise _pos_err(fdm, "faceSceneGraphNode", f"FaceDefMesh.faceSceneGraphNode is {what}; it must be a Shape "
                       "whose geometry is an IndexedFaceSet, or that IndexedFaceSet (D2, D18)", source)
    if ifs is None or ifs.fields.get("coord") is None:     # (ifs is a node here: the branches above raise)
        raise _pos_err(fdm, "faceSceneGraphNode", "FaceDefMesh.faceSceneGraphNode is an IndexedFaceSet without "
                       "coord (D2)" if ifs is target else "FaceDefMesh.faceSceneGraphNode is a Shape whose "
                       "IndexedFaceSet has no coord (D2, D18)", source)
    return ifs


def _graph_children(node: Node) -> list:
    """The nodes :meth:`FaceModel._walk_graph` visits below ``node`` (grouping children, LOD level 0, the
    chosen Switch child, a Shape's geometry)."""
    t = node.type
    if t in GROUPING:
        return list(node.fields.get("children", []))
    if t == "LOD":
        return list(node.fields.get("level", []))[:1]
    if t == "Switch":
        w = int(node.fields.get("whichChoice", -1))
        ch = node.fields.get("choice", [])
        return [ch[w]] if 0 <= w < len(ch) else []
    if t == "Shape":
        g = node.fields.get("geometry")
        return [g] if g is not None else []
    return []


def find_face(scene: Scene, face: str | None) -> Node:
    """The Face node used for decoding (D9): the first in depth-first order, or the one DEF'd ``face``;
    ValidationError when there is none."""
    if face is not None:
        node = scene.defs.get(face)
        if node is None or node.type != "Face":
            faces = [n.def_name for n in scene.find("Face") if n.def_name]
            raise ValidationError(f"no Face node DEF'd as {face!r} (D9; DEF'd Face nodes: "
                                  f"{', '.join(faces) or 'none'})", scene.source)
        return node
    for n in scene.walk():
        if n.type == "Face":
            return n
    raise ValidationError("the scene has no Face node (D9)", scene.source)


@dataclass(eq=False)
class FaceModel:
    """A decodable face (see the module docstring).

    Attributes:
        meshes: IndexedFaceSet instances (depth-first document order, D9).
        coords: distinct Coordinate nodes of those instances (first-visit order).
        transforms: Transform instances of the faceSceneGraph (depth-first order; parent links).
        tables: FaceDefTables (document order) as :class:`~mpeg4fa.model.tables.TableInfo`.
        targets: per coord, its compiled morph targets (:class:`~mpeg4fa.model.tables.CoordTargets`).
        ops: FaceDefTransform entries as :class:`~mpeg4fa.model.tables.TransformOp` (one per channel).
        feature_points: (84, 3) float64 Face-frame feature points, NaN rows where missing (D12).
        fp_present: (84,) bool.  fapu: the five raw distances (D1), NaN where not computable.
        fapu_errors: FAPU name → the D1 error raised when a table needs that FAPU.
        warnings: diagnostics found while building (D5 never-selected tables, D8 FIT, degenerate polygons).
        skipped: human-readable notes on what the model cannot animate (meshes without coord, ...).
    """

    source: str
    face: Node
    fdp: Node | None
    meshes: list[MeshInstance]
    coords: list[CoordInfo]
    transforms: list[TransformInfo]
    tables: list[_tab.TableInfo]
    targets: list[_tab.CoordTargets]
    ops: list[_tab.TransformOp]
    feature_points: np.ndarray
    fp_present: np.ndarray
    fapu: dict[str, float]
    fapu_errors: dict[str, ValidationError] = field(default_factory=dict)
    fapu_explicit: bool = False
    warnings: list[Diagnostic] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    fap_node: Node | None = None
    scene: Scene | None = None
    options: dict[str, Any] = field(default_factory=dict)
    #: the model's own memo of derived geometry (chain affines); the decoder's plans live in mpeg4fa.animate.plan
    _cache: dict[Any, Any] = field(default_factory=dict, repr=False)

    def __setattr__(self, name: str, value: Any) -> None:
        if self.__dict__.get(_frozen.FLAG):       # built: immutable (issue 17; mpeg4fa/model/_frozen.py)
            _frozen.refuse(self, name)
        object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ building
    @classmethod
    def from_scene(cls, scene: Scene, *, face: str | None = None, fapu: Mapping[str, float] | None = None,
                   displacement_order: str = "vertex", fit: str = "ignore",
                   limits: Limits | None = None) -> FaceModel:
        """Build the model of ``scene``'s Face (the first, or the one DEF'd ``face``; D9).

        ``fapu``: explicit raw FAPU distances (D1); ``displacement_order``: "vertex" | "interval" (D2);
        ``fit``: "ignore" (warn, D8) | "error".  ``limits``: :class:`~mpeg4fa.limits.Limits` (default: the
        process default): the points of all mesh instances and the morph targets must fit its memory budget
        (a USE bomb is refused with :class:`~mpeg4fa.errors.LimitError` and the numbers).  Raises :class:`ValidationError` with positions for tables
        that break D2/D4/D5/D10.
        """
        if displacement_order not in ("vertex", "interval"):
            raise ValidationError(f"displacement_order must be 'vertex' or 'interval', not {displacement_order!r}"
                                  " (D2)")
        if fit not in ("ignore", "error"):
            raise ValidationError(f"fit must be 'ignore' or 'error', not {fit!r} (D8; 'evaluate' is reserved)")
        from ..scene import expand_protos

        if getattr(scene, "protos", None):
            _budget.check_expansion(scene, limits or default_limits())
            scene = expand_protos(scene)
        src = scene.source
        face_node = find_face(scene, face)
        warnings: list[Diagnostic] = list(getattr(scene, "diagnostics", []) or [])
        fit_node = face_node.fields.get("fit")
        if fit_node is not None:
            pos = face_node.where("fit")
            msg = "FIT is parsed but ignored (evaluation rule not confirmed; DECISIONS.md D8)"
            if fit == "error":
                raise _pos_err(face_node, "fit", "the Face has a FIT, which mpeg4fa does not evaluate "
                               "(fit='error'; DECISIONS.md D8)", src)
            warnings.append(Diagnostic(msg, pos.source if pos else src, pos.line if pos else None,
                                       pos.col if pos else None, code="D8"))
        fdp = face_node.fields.get("fdp")
        pts, present, fpc = _fapu.feature_points_from_fdp(fdp, src)
        if fapu is not None:
            fapu_vals, fapu_errs, explicit = _fapu.explicit_fapu(fapu), dict[str, ValidationError](), True
        else:
            fapu_vals, fapu_errs = _fapu.fapu_from_points(pts, present, fpc, src)
            explicit = False
        model = cls(source=src, face=face_node, fdp=fdp, meshes=[], coords=[], transforms=[], tables=[],
                    targets=[], ops=[], feature_points=pts, fp_present=present, fapu=fapu_vals,
                    fapu_errors=fapu_errs, fapu_explicit=explicit, warnings=warnings,
                    fap_node=face_node.fields.get("fap"), scene=scene,
                    options={"face": face, "displacement_order": displacement_order, "fit": fit,
                             "limits": limits or default_limits()})
        if fdp is not None:
            model._walk_graph(list(fdp.fields.get("faceSceneGraph", [])))
            model._compile_tables(list(fdp.fields.get("faceDefTables", [])), displacement_order)
        else:
            model.skipped.append("the Face has no FDP: nothing to decode")
        _frozen.freeze(model)
        return model

    def _walk_graph(self, roots: list[Node]) -> None:
        coord_ids: dict[int, int] = {}
        self._check_instances(roots)
        self._instanced = 0                  # points of all mesh instances so far (issue #29: USE bombs)
        self._faces: dict[int, tuple[np.ndarray, int]] = {}
        stack: list[tuple[Node, int, tuple[int, ...], Node | None]] = [(n, -1, (), None) for n in reversed(roots)]
        mesh_k = 0
        while stack:
            node, parent, chain, shape = stack.pop()
            if node is None:
                continue
            t = node.type
            if t == "Transform":
                k = len(self.transforms)
                self.transforms.append(TransformInfo(
                    name=node.def_name or f"transform{k}", node=node, parent=parent,
                    translation=_vec(node, "translation", (0, 0, 0)), rotation=_vec(node, "rotation", (0, 0, 1, 0)),
                    scale=_vec(node, "scale", (1, 1, 1)), center=_vec(node, "center", (0, 0, 0)),
                    scale_orientation=_vec(node, "scaleOrientation", (0, 0, 1, 0))))
                parent, chain = k, chain + (k,)
            if t in GROUPING:
                kids = node.fields.get("children", [])
            elif t == "LOD":
                lv = node.fields.get("level", [])
                kids = lv[:1]
            elif t == "Switch":
                w = int(node.fields.get("whichChoice", -1))
                ch = node.fields.get("choice", [])
                kids = [ch[w]] if 0 <= w < len(ch) else []
            elif t == "Shape":
                g = node.fields.get("geometry")
                if g is not None:
                    stack.append((g, parent, chain, node))
                continue
            elif t == "IndexedFaceSet":
                self._add_mesh(node, shape, chain, coord_ids, mesh_k)
                mesh_k += 1
                continue
            else:
                continue
            for kid in reversed(list(kids)):
                if isinstance(kid, Node):
                    stack.append((kid, parent, chain, None))

    def _check_instances(self, roots: list[Node]) -> None:
        """Refuse a USE bomb with the totals before building any mesh instance (issue #29)."""
        _budget.check_instances(roots, _graph_children, self.options["limits"], self.source,
                                self.fdp.where("faceSceneGraph") if self.fdp is not None else None)

    def _add_mesh(self, ifs: Node, shape: Node | None, chain: tuple[int, ...], coord_ids: dict[int, int],
                  k: int) -> None:
        name = ifs.def_name or (shape.def_name if shape is not None else None) or f"mesh{k}"
        coord = ifs.fields.get("coord")
        if coord is None:
            self.skipped.append(f"IndexedFaceSet {name} has no coord: not output")
            return
        for fname, want in (("coord", "Coordinate"), ("texCoord", "TextureCoordinate"), ("color", "Color")):
            v = ifs.fields.get(fname)
            if v is not None and (not isinstance(v, Node) or v.type != want):  # a scene built in code (D18)
                got = v.type if isinstance(v, Node) else type(v).__name__
                raise _pos_err(ifs, fname, f"IndexedFaceSet.{fname} needs a {want} node, found {got}", self.source)
        if id(coord) not in coord_ids:
            pts = np.asarray(coord.fields.get("point", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
            if not np.all(np.isfinite(pts)):
                raise _pos_err(coord, "point", "Coordinate.point holds a non-finite number (D10)", self.source)
            coord_ids[id(coord)] = len(self.coords)
            self.coords.append(CoordInfo(coord, pts))
        ci = coord_ids[id(coord)]
        n = self.coords[ci].neutral.shape[0]
        self._instanced += n
        limits: Limits = self.options["limits"]
        if self._instanced * POINT_BYTES > limits.memory_budget:
            pos = ifs.pos
            raise LimitError(
                f"mesh instance {len(self.meshes) + 1} ({name}, {n} points) brings the face model to "
                f"{self._instanced} instanced points; at {POINT_BYTES} bytes each they need more than the memory "
                f"budget of {limits.memory_budget} bytes (Limits.memory_budget, MPEG4FA_MEMORY_BUDGET; a USE'd "
                f"mesh counts once per instance)", source=pos.source if pos else self.source,
                line=pos.line if pos else None, col=pos.col if pos else None)
        cached = self._faces.get(id(ifs))
        if cached is None:                   # one triangulation per IndexedFaceSet, shared by its instances
            cached = self._faces[id(ifs)] = triangulate(ifs, n, self.source)
        faces, degenerate = cached
        if degenerate:
            pos = ifs.where("coordIndex")
            self.warnings.append(Diagnostic(
                f"IndexedFaceSet {name}: {degenerate} polygon(s) with fewer than 3 vertices give no triangle",
                pos.source if pos else self.source, pos.line if pos else None, pos.col if pos else None))
        color = None
        if shape is not None:
            app = shape.fields.get("appearance")
            mat = app.fields.get("material") if app is not None else None
            if mat is not None:
                color = _vec(mat, "diffuseColor", (0.8, 0.8, 0.8))
        cidx = np.asarray(ifs.fields.get("coordIndex", np.zeros(0, np.int64)), dtype=np.int64).ravel()
        tex = None
        tc = ifs.fields.get("texCoord")
        if tc is not None:
            tcp = np.asarray(tc.fields.get("point", np.zeros((0, 2))), dtype=np.float64).reshape(-1, 2)
            tci = np.asarray(ifs.fields.get("texCoordIndex", np.zeros(0, np.int64)), dtype=np.int64).ravel()
            tex = _per_vertex(tcp, tci, cidx, n)
            if tex is None:
                self.skipped.append(f"IndexedFaceSet {name}: per-corner texture coordinates are not passed on")
        vcol = None
        col = ifs.fields.get("color")
        if col is not None and ifs.fields.get("colorPerVertex", True) is not False:
            cc = np.asarray(col.fields.get("color", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
            cci = np.asarray(ifs.fields.get("colorIndex", np.zeros(0, np.int64)), dtype=np.int64).ravel()
            vcol = _per_vertex(cc, cci, cidx, n)
        self.meshes.append(MeshInstance(name, ifs, shape, ci, chain, faces, color, vcol, tex,
                                        self.coords[ci].neutral))

    def _compile_tables(self, tables: list[Node], order: str) -> None:
        src = self.source
        ifs_coord = {id(m.node): m.coord for m in self.meshes}
        transform_nodes = {id(t.node) for t in self.transforms}
        builders = [_tab.CoordTargetsBuilder() for _ in self.coords]
        self._target_bytes = 0               # estimated memory of the morph targets (issue #29)
        _budget.check_targets(tables, self.options["limits"], src)
        entry_id = 0
        for ti, tnode in enumerate(tables):
            if tnode is None:
                continue
            if tnode.type != "FaceDefTables":
                raise _pos_err(tnode, "fapID", f"faceDefTables holds a {tnode.type} node, not FaceDefTables", src)
            fap_id, select = _tab.check_table_key(tnode, src, self.warnings)
            channels = _tab.table_channels(fap_id, select)
            info = _tab.TableInfo(len(self.tables), fap_id, select if fap_id in (1, 2) else 0, tnode, channels)
            self.tables.append(info)
            label = _tab.table_label(fap_id, info.select)
            for mi, fdm in enumerate(tnode.fields.get("faceDefMesh", [])):
                target = mesh_target(fdm, src)
                if id(target) not in ifs_coord:
                    raise _pos_err(fdm, "faceSceneGraphNode", "FaceDefMesh.faceSceneGraphNode is not reachable "
                                   "from fdp.faceSceneGraph (D2, D9)", src)
                c = ifs_coord[id(target)]
                b, ci, dk = _tab.compile_mesh_entry(fdm, self.coords[c].neutral.shape[0], order, src)
                info.n_mesh += 1
                if not channels or ci.shape[0] == 0:
                    entry_id += 1
                    continue
                ct = builders[c]
                n_int = b.shape[0] - 1
                self._target_bytes += n_int * (TARGET_BYTES + 24 * ci.shape[0])
                if self._target_bytes > self.options["limits"].memory_budget:
                    pos = fdm.where("intervalBorders")
                    raise LimitError(
                        f"{label}: the morph targets of the tables so far ({sum(len(t.lo) for t in builders)}"
                        f" + {n_int} intervals) need about {self._target_bytes} bytes, more than the memory budget"
                        f" of {self.options['limits'].memory_budget} bytes (Limits.memory_budget, "
                        f"MPEG4FA_MEMORY_BUDGET)", source=pos.source if pos else src,
                        line=pos.line if pos else None, col=pos.col if pos else None)
                ch = (channels[0], channels[1] if len(channels) > 1 else -1)
                for j in range(n_int):
                    ct.add(info.index, entry_id, j, fap_id, info.select, float(b[j]), float(b[j + 1]), j == 0,
                           j == n_int - 1, ch, ci, dk[:, j, :], f"{label}_m{mi}_i{j}")
                entry_id += 1
            for ei, fdt in enumerate(tnode.fields.get("faceDefTransform", [])):
                target = fdt.fields.get("faceSceneGraphNode")
                if target is None or target.type != "Transform":
                    what = "NULL" if target is None else f"a {target.type}"
                    raise _pos_err(fdt, "faceSceneGraphNode", f"FaceDefTransform.faceSceneGraphNode is {what}; it "
                                   "must be a Transform (D4)", src)
                if id(target) not in transform_nodes:
                    raise _pos_err(fdt, "faceSceneGraphNode", "FaceDefTransform.faceSceneGraphNode is not "
                                   "reachable from fdp.faceSceneGraph (D4, D9)", src)
                kind, axis, angle, vec = _tab.compile_transform_entry(fdt, src)
                info.n_transform += 1
                for slot, chan in enumerate(channels):
                    self.ops.append(_tab.TransformOp(target, info.index, ei, fap_id, info.select, slot, chan, kind,
                                                     axis, angle, vec))
        self.targets = [b.build() for b in builders]
        self.ops.sort(key=lambda op: op.order_key)
        self._duplicate_warnings()

    def _duplicate_warnings(self) -> None:
        """D13: tables with the same key all apply; say so once per key, at the last of them."""
        by_key: dict[tuple[int, int], list[_tab.TableInfo]] = {}
        for t in self.tables:
            if t.selected:
                by_key.setdefault((t.fap_id, t.select), []).append(t)
        for (f, sel), ts in by_key.items():
            if len(ts) < 2:
                continue
            if f == 1:
                what = f"viseme {sel} ({spec.viseme(sel).label})"
            elif f == 2:
                what = f"expression {sel} ({spec.expression(sel).name})"
            else:
                what = f"FAP {f} ({spec.FAP_NAMES[f]})"
            lines = [t.node.pos.line for t in ts if t.node.pos is not None]
            where = f" (lines {', '.join(map(str, lines))})" if len(lines) == len(ts) else ""
            pos = ts[-1].node.pos
            self.warnings.append(Diagnostic(
                f"{what} has {len(ts)} FaceDefTables{where}; their effects add", pos.source if pos else self.source,
                pos.line if pos else None, pos.col if pos else None, code="D13"))

    # ------------------------------------------------------------------ queries
    @property
    def name(self) -> str:
        """The scene file's base name, for messages (D11: "... has no FaceDefTables in face.wrl")."""
        return os.path.basename(self.source) or self.source

    @property
    def fap_units(self) -> np.ndarray:
        """(69,) float64 FAPU_f per FAP number (D1): /1024 lengths, AU, 1 for FAP 1/2; NaN where the FAPU
        distance is not available (see ``fapu_errors``)."""
        vals = {k: (v if k not in self.fapu_errors else math.nan) for k, v in self.fapu.items()}
        return spec.fap_unit_values(vals)

    def has_table(self, fap_id: int, select: int = 0) -> bool:
        """Whether a selectable table with this key exists (select only matters for FAP 1/2, D5)."""
        for t in self.tables:
            if t.fap_id == fap_id and t.selected and (fap_id > 2 or t.select == select):
                return True
        return False

    def table_keys(self) -> set[tuple[int, int]]:
        """Keys (fap_id, select; select 0 for low-level) of all selectable tables."""
        return {(t.fap_id, t.select) for t in self.tables if t.selected}

    def instance_affine(self, mesh: MeshInstance) -> tuple[np.ndarray, np.ndarray]:
        """Neutral Face-frame affine (3, 3), (3,) of a mesh instance's Transform chain (D9).  Chain prefixes are
        cached: USE'd subgraphs share them, so N instances under a depth-d chain cost O(N + d), not O(N·d)."""
        cache = self._cache.setdefault("chain_affine", {})
        node_aff = self._cache.setdefault("node_affine", {})   # instances of one Transform node share it
        chain = mesh.chain
        j = len(chain)
        while j and chain[:j] not in cache:
            j -= 1
        lin, off = cache[chain[:j]] if j else (np.eye(3), np.zeros(3))
        for i in range(j, len(chain)):  # outermost first
            tr = self.transforms[chain[i]]
            aff = node_aff.get(id(tr.node))
            if aff is None:
                aff = node_aff[id(tr.node)] = tr.affine()
            lin, off = compose((lin, off), aff)
            cache[chain[:i + 1]] = (lin, off)
        return lin.copy(), off.copy()

    def neutral_points(self) -> list[np.ndarray]:
        """Per mesh instance, (N, 3) float64 neutral points in the Face frame (D9)."""
        out = []
        for m in self.meshes:
            lin, off = self.instance_affine(m)
            out.append(self.coords[m.coord].neutral @ lin.T + off)
        return out

    def deform(self, fap_values: Any = None, **options: Any) -> list[np.ndarray]:
        """One frame (D3–D5, D9): per mesh instance (N, 3) float32 Face-frame points.

        ``fap_values``: a mapping {fap_id: P} for FAPs 3..68, plus optional keys ``"viseme"`` (v1, v2, b[,
        def]) and ``"expression"`` (e1, i1, e2, i2[, init, def]); or a one-frame FapStream.  ``options`` are
        those of :func:`mpeg4fa.decode` that apply to one frame (beyond, table_units, transform_units,
        highlevel_amplitude).
        """
        import importlib

        # the decoder lives in mpeg4fa.animate, which depends on this package (never the other way round): the
        # convenience looks it up when called (mpeg4fa.animate.deform_frame is the same function)
        return importlib.import_module("mpeg4fa.animate.decoder").deform_frame(self, fap_values, **options)

    def __repr__(self) -> str:
        return (f"<FaceModel {self.name}: {len(self.meshes)} meshes, {len(self.transforms)} transforms, "
                f"{len(self.tables)} tables>")
