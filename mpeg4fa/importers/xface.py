"""Xface FDP (``.fdp`` XML) → MPEG-4 face model.

An Xface FDP names the model's meshes (entity "Rest": a VRML or OBJ file whose k-th IndexedFaceSet /
object is sub-mesh ``<file>_k``), the FAPU distances, and per feature point: the sub-mesh and vertex it sits
on (``affects``, ``index``), a region of vertices (``<indices>``) and influences ``<influence fap type
weight>``.  The ``fap`` attribute is zero-based (FAP number − 1); where that reading names a FAP whose feature
point is not this one but the one-based reading does (Xface writes 57/58 for FPs 8.7/8.8), the one-based
reading is used and reported.

Influence model (mpeg4fa's statement of Xface's raised-cosine falloff; Xface's code was not consulted): for
a FAP f with value P, region vertex v of feature point c moves by

    Δ_v = P · FAPU_f · dir_f · weight · w_v,   w_v = (1 + cos(π · d_v / R)) / 2,

with d_v the distance from v to c (``RaisedCosInfluenceSph``: Euclidean; ``...WaveX`` / ``...WaveY``: the
|x| or |y| difference only) and R the largest such distance in the region.  It is linear in P, so each
influence becomes a FaceDefMesh with ``intervalBorders [-L 0 L]`` (L = the FAP's documented bound) and the
same displacement D_v = dir_f · weight · w_v on both intervals: the MPEG-4 decode (D3) reproduces it exactly,
and :func:`residual` measures that against :func:`xface_displacement`, a direct evaluation.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import spec
from .._io import read_text_lenient
from ..errors import ParseError, ValidationError
from ._scene import MeshPart, MeshTable, face_scene

if TYPE_CHECKING:
    from ..scene.nodes import Scene

INFLUENCE_TYPES = ("RaisedCosInfluenceSph", "RaisedCosInfluenceWaveX", "RaisedCosInfluenceWaveY")


@dataclass(eq=False)
class Influence:
    fap: int
    type: str
    weight: float
    raw_fap: int


@dataclass(eq=False)
class XfacePoint:
    name: str
    submesh: str
    index: int
    region: np.ndarray
    influences: list[Influence]
    line: int = 0


@dataclass(eq=False)
class XfaceFdp:
    """A parsed Xface FDP: fapu (five raw distances), rest mesh file + format, sub-mesh binds, points."""

    fapu: dict[str, float]
    rest_file: str
    rest_format: str
    binds: dict[str, dict]
    points: list[XfacePoint]
    entities: list[tuple[str, str, str]]
    source: str
    notes: list[str] = field(default_factory=list)


def _line_of(text: str, needle: str, start: int = 0) -> tuple[int, int]:
    i = text.find(needle, start)
    return (text.count("\n", 0, i) + 1, i + 1) if i >= 0 else (1, 0)


def parse_fdp(text: str, source: str = "<fdp>") -> XfaceFdp:
    """Parse Xface FDP XML text."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        raise ParseError(f"not well-formed XML: {exc.msg if hasattr(exc, 'msg') else exc}", source=source,
                         line=line, col=col + 1) from None
    if root.tag != "xfdp":
        raise ParseError(f"expected an <xfdp> document, found <{root.tag}>", source=source, line=1, col=1)
    fapu_el = root.find("head/fapu")
    fapu: dict[str, float] = {}
    if fapu_el is not None:
        for name in spec.FAPU_NAMES:
            if name in fapu_el.attrib:
                try:
                    v = float(fapu_el.attrib[name])
                except ValueError:
                    v = math.nan
                if not math.isfinite(v) or v <= 0:
                    line, _ = _line_of(text, "<fapu")
                    raise ParseError(f"<fapu {name}={fapu_el.attrib[name]!r}> must be a finite number > 0",
                                     source=source, line=line, col=1)
                fapu[name] = v
    rest_file, rest_format, binds, entities = "", "", {}, []
    for ent in root.iter("entity"):
        mesh = ent.find("mesh")
        entities.append((ent.get("alias", ""), ent.get("category", ""), mesh.get("file", "") if mesh is not None else ""))
        if ent.get("alias") == "Rest" and mesh is not None:
            rest_file, rest_format = mesh.get("file", ""), mesh.get("format", "")
            for b in ent.findall("bind"):
                binds[b.get("submesh", "")] = dict(b.attrib)
    points: list[XfacePoint] = []
    search = 0
    notes: list[str] = []
    for el in root.iter("fdp"):
        line, _ = _line_of(text, "<fdp ", search)
        search = text.find("<fdp ", search) + 1
        name = el.get("name", "")
        try:
            spec.feature_point(name)
        except ValidationError:
            raise ParseError(f"<fdp name={name!r}> is not an MPEG-4 feature point", source=source, line=line,
                             col=1) from None
        try:
            index = int(el.get("index", ""))
            region = np.array([int(t) for t in (el.findtext("indices") or "").split()], np.int64)
        except ValueError:
            raise ParseError(f"<fdp name={name!r}>: index and indices must be integers", source=source,
                             line=line, col=1) from None
        infl = []
        for inf in el.findall("influence"):
            try:
                raw, weight = int(inf.get("fap", "")), float(inf.get("weight", ""))
            except ValueError:
                raise ParseError(f"<fdp name={name!r}>: influence fap/weight must be numbers", source=source,
                                 line=line, col=1) from None
            if not math.isfinite(weight):
                raise ParseError(f"<fdp name={name!r}>: influence weight is not finite", source=source,
                                 line=line, col=1)
            kind = inf.get("type", "")
            if kind not in INFLUENCE_TYPES:
                raise ParseError(f"<fdp name={name!r}>: unknown influence type {kind!r} (known: "
                                 f"{', '.join(INFLUENCE_TYPES)})", source=source, line=line, col=1)
            fap = _fap_number(raw, name)
            if fap is None:
                raise ParseError(f"<fdp name={name!r}>: influence fap={raw} is outside 0..67", source=source,
                                 line=line, col=1)
            if fap != raw + 1:
                notes.append(f"feature point {name}: fap={raw} read one-based as FAP {fap} ({spec.fap(fap).name})")
            infl.append(Influence(fap, kind, weight, raw))
        points.append(XfacePoint(name, el.get("affects", ""), index, region, infl, line))
    return XfaceFdp(fapu, rest_file, rest_format, binds, points, entities, source, notes)


def _fap_number(raw: int, fp: str) -> int | None:
    if not 0 <= raw <= 67:
        return None
    zero_based = raw + 1
    if spec.fap(zero_based).fdp_point != fp and 1 <= raw and spec.fap(raw).fdp_point == fp:
        return raw
    return zero_based


def read_fdp(path: str | Path) -> XfaceFdp:
    text = read_text_lenient(path)
    return parse_fdp(text, str(path))


def load_submeshes(path: Path, fmt: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The sub-meshes of an Xface mesh file: (points (N, 3), triangles (F, 3)) in file order."""
    if not path.is_file():
        raise ValidationError(f"{path}: the FDP's mesh file is missing")
    if fmt.lower() == "obj" or path.suffix.lower() == ".obj":
        import trimesh

        loaded: Any = trimesh.load(str(path), process=False, maintain_order=True, force="scene", group_material=False)
        return [(np.asarray(g.vertices, float), np.asarray(g.faces, np.int64)) for g in loaded.geometry.values()]
    from ..model.facemodel import triangulate
    from ..scene import load
    from ..validate.scene_checks import coord_points

    scene = load(path)
    out = []
    for node in scene.find("IndexedFaceSet"):
        points = coord_points(node)
        faces, _ = triangulate(node, len(points), str(path))
        out.append((points, faces.astype(np.int64)))
    return out


def influence_weights(V: np.ndarray, centre: np.ndarray, region: np.ndarray, kind: str) -> np.ndarray:
    """(K,) raised-cosine weights w_v of the region vertices (see the module docstring)."""
    diff = V[region] - centre
    if kind == "RaisedCosInfluenceWaveX":
        d = np.abs(diff[:, 0])
    elif kind == "RaisedCosInfluenceWaveY":
        d = np.abs(diff[:, 1])
    else:
        d = np.linalg.norm(diff, axis=1)
    R = float(d.max()) if len(d) else 0.0
    if R <= 0:
        return np.ones(len(region))
    return 0.5 * (1.0 + np.cos(np.pi * np.minimum(d / R, 1.0)))


@dataclass
class XfaceImport:
    """What :func:`import_xface` built: the scene plus everything :func:`residual` needs."""

    scene: Scene
    parts: list[MeshPart]
    fdp: XfaceFdp
    part_of: dict[str, int]
    notes: list[str]


def import_xface(fdp_path: str | Path, mesh_path: str | Path | None = None) -> XfaceImport:
    """Import an Xface FDP with its Rest mesh (``mesh_path`` overrides the file the FDP names)."""
    fdp = read_fdp(fdp_path)
    base = Path(fdp_path).parent
    mesh_file = Path(mesh_path) if mesh_path else base / fdp.rest_file
    subs = load_submeshes(mesh_file, fdp.rest_format)
    stem = Path(fdp.rest_file or mesh_file.name).name
    part_of = {f"{stem}_{k}": k for k in range(len(subs))}
    colours = {"Hair": (0.25, 0.17, 0.1), "LeftEye": (0.95, 0.95, 0.95), "RightEye": (0.95, 0.95, 0.95),
               "LowerTeeth": (0.95, 0.93, 0.85), "UpperTeeth": (0.95, 0.93, 0.85), "Tongue": (0.8, 0.35, 0.35)}
    parts = []
    for k, (V, F) in enumerate(subs):
        item = fdp.binds.get(f"{stem}_{k}", {}).get("item", f"Mesh{k}")
        parts.append(MeshPart(item if item.isidentifier() else f"Mesh{k}", V, F, colours.get(item, (0.85, 0.68, 0.58))))
    notes = list(fdp.notes)
    pts, est = _feature_points(fdp, parts, part_of)
    if est:
        notes.append("estimated feature points (not in the FDP): " + " ".join(est))
    tables: dict[int, MeshTable] = {}
    for p in fdp.points:
        if p.submesh not in part_of:
            raise ValidationError(f"{fdp.source}:{p.line}: feature point {p.name} affects unknown sub-mesh "
                                  f"{p.submesh!r} (the mesh file has {len(parts)})")
        k = part_of[p.submesh]
        V = parts[k].points
        if not 0 <= p.index < len(V) or (len(p.region) and (p.region.min() < 0 or p.region.max() >= len(V))):
            raise ValidationError(f"{fdp.source}:{p.line}: feature point {p.name}: vertex index outside "
                                  f"0..{len(V) - 1} of {p.submesh}")
        for inf in p.influences:
            d = spec.fap(inf.fap).direction
            if d is None:
                notes.append(f"feature point {p.name}: FAP {inf.fap} is a rotation; its influence is not imported")
                continue
            region = np.unique(np.append(p.region, p.index))
            w = influence_weights(V, V[p.index], region, inf.type) * inf.weight
            f = spec.fap(inf.fap)
            L = int(f.documented_range[1])       # B·QP (D10)
            disp = np.repeat((w[:, None] * np.asarray(d))[:, None, :], 2, axis=1)
            tables.setdefault(inf.fap, MeshTable(inf.fap)).entries.append((k, np.array([-L, 0, L]), region, disp))
    info = [f"imported from {Path(str(fdp_path)).name} by mpeg4fa (Xface FDP)"]
    scene = face_scene(parts, pts, [tables[f] for f in sorted(tables)], str(fdp_path), info)
    return XfaceImport(scene, parts, fdp, part_of, notes)


def _feature_points(fdp: XfaceFdp, parts: list[MeshPart], part_of: dict[str, int]) -> tuple[np.ndarray, list[str]]:
    pts = np.full((84, 3), np.nan)
    for p in fdp.points:
        i = spec.fdp_index(p.name)
        if np.isnan(pts[i]).any() and p.submesh in part_of and 0 <= p.index < len(parts[part_of[p.submesh]].points):
            pts[i] = parts[part_of[p.submesh]].points[p.index]
    est = []
    known = ~np.isnan(pts).any(axis=1)
    centre = np.nanmean(pts, axis=0) if known.any() else np.concatenate([q.points for q in parts]).mean(axis=0)
    x0 = float(np.nanmedian(pts[[q.fdp_index for q in spec.feature_points() if not q.mirror], 0])) \
        if any(known[q.fdp_index] for q in spec.feature_points() if not q.mirror) else float(centre[0])
    fapu_pairs = {("3.3", "3.1"): ("IRISD0", 1, -1), ("3.4", "3.2"): ("IRISD0", 1, -1)}
    for q in spec.feature_points():
        i = q.fdp_index
        if known[i]:
            continue
        est.append(q.label)
        if (q.label, q.mirror) in fapu_pairs and known[spec.fdp_index(q.mirror)] and "IRISD0" in fdp.fapu:
            pts[i] = pts[spec.fdp_index(q.mirror)] - np.array([0, fdp.fapu["IRISD0"], 0])
        elif q.mirror and known[spec.fdp_index(q.mirror)]:
            m = pts[spec.fdp_index(q.mirror)]
            pts[i] = (2 * x0 - m[0], m[1], m[2])
        else:
            group = [r.fdp_index for r in spec.feature_points() if r.group == q.group and known[r.fdp_index]]
            pts[i] = pts[group].mean(axis=0) if group else centre
    return pts, est


def xface_displacement(imp: XfaceImport, fap_values: dict[int, float]) -> list[np.ndarray]:
    """Direct evaluation of the influence model: per part (N, 3) displaced points."""
    out = [p.points.astype(float).copy() for p in imp.parts]
    fapu = imp.fdp.fapu
    units = spec.fap_unit_values(fapu) if len(fapu) == 5 else None
    for p in imp.fdp.points:
        k = imp.part_of[p.submesh]
        V = imp.parts[k].points
        region = np.unique(np.append(p.region, p.index))
        for inf in p.influences:
            P = fap_values.get(inf.fap, 0.0)
            d = spec.fap(inf.fap).direction
            if not P or d is None or units is None:
                continue
            w = influence_weights(V, V[p.index], region, inf.type)
            out[k][region] += P * units[inf.fap] * inf.weight * w[:, None] * np.asarray(d)
    return out


def residual(imp: XfaceImport, fap_values: dict[int, float]) -> float:
    """Largest distance between the MPEG-4 decode of the imported model and the direct evaluation, for one
    frame of FAP values (model units).  The decode uses the FDP's own FAPU (D1 option ``fapu``)."""
    from ..model import FaceModel

    model = FaceModel.from_scene(imp.scene, fapu=imp.fdp.fapu)
    got = model.deform(fap_values)
    want = xface_displacement(imp, fap_values)
    return max(float(np.abs(np.asarray(g, float) - w).max()) for g, w in zip(got, want))
