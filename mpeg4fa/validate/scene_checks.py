"""Checks that need only the scene graph: FDP points and FAPU (D1, D12), FaceDefTables layout (D2, D4, D5,
D13), coverage (D11) and mesh sanity of every IndexedFaceSet of the faceSceneGraph."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from .. import spec
from ..scene.nodes import Node, Scene
from .findings import Collector

#: plausible ratios of each FAPU distance to ES0 for a human face (FDP004): (low, high)
FAPU_RATIO_BOUNDS = {"IRISD0": (0.08, 0.40), "ENS0": (0.35, 1.30), "MNS0": (0.12, 0.70), "MW0": (0.40, 1.30)}
#: mirror tolerance (FDP006) as a fraction of ES0
MIRROR_TOLERANCE = 0.10


def find_face(scene: Scene, face: str | None = None) -> Node | None:
    """The Face node used for decoding (D9, :func:`mpeg4fa.model.facemodel.find_face`), or None."""
    from ..errors import ValidationError
    from ..model.facemodel import find_face as model_find_face

    try:
        return model_find_face(scene, face)
    except ValidationError:
        return None


def _walk(nodes: list[Node]):
    stack = list(reversed(nodes))
    while stack:
        n = stack.pop()
        yield n
        stack.extend(reversed(list(n.children())))


def graph_nodes(fdp: Node) -> tuple[set[int], list[Node]]:
    """ids of every node reachable from fdp.faceSceneGraph, and the distinct IndexedFaceSets in order."""
    ids: set[int] = set()
    ifs: list[Node] = []
    for n in _walk(list(fdp.get("faceSceneGraph") or [])):
        if id(n) in ids:
            continue
        ids.add(id(n))
        if n.type == "IndexedFaceSet":
            ifs.append(n)
    return ids, ifs


def coord_points(ifs: Node) -> np.ndarray:
    coord = ifs.get("coord")
    if coord is None:
        return np.zeros((0, 3))
    return np.asarray(coord.get("point"), dtype=np.float64).reshape(-1, 3)


def polygons(coord_index: np.ndarray) -> list[np.ndarray]:
    """Split a -1-separated coordIndex into polygons (a missing final -1 is allowed)."""
    ci = np.asarray(coord_index, dtype=np.int64)
    cuts = np.nonzero(ci == -1)[0]
    out, start = [], 0
    for c in cuts.tolist() + [len(ci)]:
        if c > start:
            out.append(ci[start:c])
        start = c + 1
    return out


def check_feature_points(fdp: Node, col: Collector) -> tuple[np.ndarray | None, dict[str, float] | None]:
    """FDP001/002/003/004/006/007.  Returns (84, 3) points with NaN rows for missing ones, and the raw FAPU."""
    fpc = fdp.get("featurePointsCoord")
    pos = fdp.where("featurePointsCoord")
    pts = np.zeros((0, 3)) if fpc is None else np.asarray(fpc.get("point"), float).reshape(-1, 3)
    where = (fpc.where("point") if fpc is not None else None) or pos
    n = len(pts)
    if n > spec.N_FEATURE_POINTS:
        col.add("FDP002", f"featurePointsCoord has {n} points; at most 84 (D12)", where)
        pts = pts[:spec.N_FEATURE_POINTS]
    full = np.full((spec.N_FEATURE_POINTS, 3), np.nan)
    full[:len(pts)] = pts
    if n < spec.N_FEATURE_POINTS:
        missing = spec.FEATURE_POINT_LABELS[n:]
        shown = " ".join(missing[:12]) + (" ..." if len(missing) > 12 else "")
        col.add("FDP001", f"featurePointsCoord has {n} of 84 points; missing {len(missing)}: {shown}", where,
                hint="points are listed in fdp_index order (D12)")
    fapu: dict[str, float] = {}
    for name, (a, b, axis) in spec.FAPU_DEFINITIONS.items():
        ia, ib = spec.fdp_index(a), spec.fdp_index(b)
        if np.isnan(full[ia]).any() or np.isnan(full[ib]).any():
            lacking = a if np.isnan(full[ia]).any() else b
            col.add("FDP003", f"{name} needs feature point {lacking} (fdp_index {spec.fdp_index(lacking)}); "
                    f"featurePointsCoord has {n} points", where)
            continue
        value = float(full[ia, axis] - full[ib, axis])
        fapu[name] = value
        if value <= 0:
            ax = "xyz"[axis]
            col.add("FDP003", f"{name} = {a}.{ax} - {b}.{ax} = {value:g} is not positive (feature points {a} "
                    f"[fdp_index {ia}] and {b} [fdp_index {ib}])", where,
                    hint="+x must point to the face's left, +y up (MPEG4-FBA.md §4.2)")
    if len(fapu) == 5 and all(v > 0 for v in fapu.values()):
        es = fapu["ES0"]
        for name, (lo, hi) in FAPU_RATIO_BOUNDS.items():
            r = fapu[name] / es
            if not lo <= r <= hi:
                col.add("FDP004", f"{name}/ES0 = {r:.3f} is outside the plausible {lo}..{hi}", where)
        i32, i34 = spec.fdp_index("3.2"), spec.fdp_index("3.4")
        if not (np.isnan(full[i32]).any() or np.isnan(full[i34]).any()):
            right = float(full[i32, 1] - full[i34, 1])
            if abs(right - fapu["IRISD0"]) > 0.02 * fapu["IRISD0"]:
                col.add("FDP007", f"right-eye IRISD0 (3.2.y - 3.4.y) = {right:g}; left-eye value used: "
                        f"{fapu['IRISD0']:g} (D1)", where)
        _check_mirrors(full, es, where, col)
    return full, (fapu if len(fapu) == 5 else None)


def _check_mirrors(pts: np.ndarray, es: float, where, col: Collector) -> None:
    # midline: mean x of the unpaired points in the middle of the face (those without a mirror)
    mid = [p.fdp_index for p in spec.feature_points() if not p.mirror and not np.isnan(pts[p.fdp_index]).any()]
    x0 = float(np.median(pts[mid, 0])) if mid else 0.0
    done = set()
    for p in spec.feature_points():
        if not p.mirror or p.label in done:
            continue
        q = spec.feature_point(p.mirror)
        done.update({p.label, q.label})
        a, b = pts[p.fdp_index], pts[q.fdp_index]
        if np.isnan(a).any() or np.isnan(b).any():
            continue
        mirrored = np.array([2 * x0 - b[0], b[1], b[2]])
        err = float(np.linalg.norm(a - mirrored))
        if err > MIRROR_TOLERANCE * es:
            col.add("FDP006", f"feature points {p.label} and {q.label} are not mirror images about x = {x0:g} "
                    f"(off by {err:.3g}, tolerance {MIRROR_TOLERANCE:g} x ES0)", where)


def check_tables(fdp: Node, graph_ids: set[int], col: Collector) -> dict[tuple[int, int], list[Node]]:
    """TAB001..TAB009 for every FaceDefTables; returns the tables grouped by key (D5 keys)."""
    by_key: dict[tuple[int, int], list[Node]] = defaultdict(list)
    for table in fdp.get("faceDefTables") or []:
        fap_id = int(table.get("fapID"))
        sel = int(table.get("highLevelSelect"))
        if not 1 <= fap_id <= 68:
            col.add("TAB001", f"fapID {fap_id} is outside 1..68", table.where("fapID"))
            continue
        key = (fap_id, sel if fap_id in (1, 2) else 0)
        by_key[key].append(table)
        if fap_id == 1 and not 1 <= sel <= 14 or fap_id == 2 and not 1 <= sel <= 6:
            kind = "viseme" if fap_id == 1 else "expression"
            top = 14 if fap_id == 1 else 6
            col.add("TAB003", f"FAP {fap_id} table with highLevelSelect {sel} is never selected ({kind}s are "
                    f"1..{top})", table.where("highLevelSelect"))
        for mesh in table.get("faceDefMesh") or []:
            _check_mesh_table(mesh, graph_ids, col)
        for tr in table.get("faceDefTransform") or []:
            _check_transform_table(tr, graph_ids, col)
    for key, tables in by_key.items():
        if len(tables) > 1:
            lines = ", ".join(str(t.pos.line) if t.pos else "?" for t in tables)
            name = _key_name(key)
            col.add("TAB002", f"{name} has {len(tables)} FaceDefTables (lines {lines}); their effects add (D13)",
                    tables[1].pos)
    return by_key


def _key_name(key: tuple[int, int]) -> str:
    fap_id, sel = key
    if fap_id == 1:
        return f"viseme {sel} ({spec.viseme(sel).label if 0 <= sel <= 14 else '?'})"
    if fap_id == 2:
        return f"expression {sel} ({spec.expression(sel).name if 0 <= sel <= 6 else '?'})"
    return f"FAP {fap_id} ({spec.fap(fap_id).name})"


def _check_mesh_table(mesh: Node, graph_ids: set[int], col: Collector) -> None:
    target = mesh.get("faceSceneGraphNode")
    borders = np.asarray(mesh.get("intervalBorders"), dtype=np.int64)
    ci = np.asarray(mesh.get("coordIndex"), dtype=np.int64)
    disp = np.asarray(mesh.get("displacements"), dtype=np.float64).reshape(-1, 3)
    shape = None
    if target is not None and target.type == "Shape":  # the BIFS-typed form (D18 rule 2)
        shape, target = target, target.get("geometry")
    if target is None or target.type != "IndexedFaceSet" or target.get("coord") is None:
        what = "NULL" if target is None else target.type
        if shape is not None:
            what = f"a Shape with {'no geometry' if target is None else what + ' geometry'}"
        col.add("TAB007", f"FaceDefMesh faceSceneGraphNode is {what}; expected a Shape whose geometry is an "
                "IndexedFaceSet with a coord, or that IndexedFaceSet (D2, D18)", mesh.where("faceSceneGraphNode"))
        n_points = None
    else:
        n_points = len(coord_points(target))
        if id(target) not in graph_ids:
            col.add("TAB007", "FaceDefMesh faceSceneGraphNode is not reachable from fdp.faceSceneGraph (D9)",
                    mesh.where("faceSceneGraphNode"))
    n = len(borders)
    ok_borders = True
    if n < 2:
        col.add("TAB004", f"intervalBorders has {n} items; at least 2 are needed (D2)", mesh.where("intervalBorders"))
        ok_borders = False
    else:
        bad = np.nonzero(np.diff(borders) <= 0)[0]
        if len(bad):
            i = int(bad[0]) + 1
            col.add("TAB004", f"intervalBorders must be strictly increasing (item {i + 1}: {borders[i]} after "
                    f"{borders[i - 1]})", mesh.where("intervalBorders"))
            ok_borders = False
        zeros = int(np.count_nonzero(borders == 0))
        if zeros != 1:
            col.add("TAB004", f"intervalBorders must contain exactly one 0 (found {'none' if zeros == 0 else zeros})",
                    mesh.where("intervalBorders"))
            ok_borders = False
    k = len(ci)
    if k == 0:
        col.add("TAB009", "FaceDefMesh lists no vertices; it has no effect", mesh.pos)
    if n_points is not None:
        out = np.nonzero((ci < 0) | (ci >= n_points))[0]
        if len(out):
            i = int(out[0])
            col.add("TAB006", f"coordIndex item {i + 1} = {ci[i]} is outside 0..{n_points - 1}",
                    mesh.where("coordIndex"))
    if k:
        _, first, counts = np.unique(ci, return_index=True, return_counts=True)
        if (counts > 1).any():
            order = np.argsort(ci, kind="stable")
            dup_pos = next(int(order[j + 1]) for j in range(k - 1) if ci[order[j]] == ci[order[j + 1]])
            col.add("TAB006", f"coordIndex item {dup_pos + 1} repeats vertex {ci[dup_pos]}", mesh.where("coordIndex"))
    if ok_borders and len(disp) != k * (n - 1):
        col.add("TAB005", f"displacements has {len(disp)} vectors; expected K×(N−1) = {k}×{n - 1} = {k * (n - 1)}",
                mesh.where("displacements"))


def _check_transform_table(tr: Node, graph_ids: set[int], col: Collector) -> None:
    target = tr.get("faceSceneGraphNode")
    if target is None or target.type != "Transform":
        what = "NULL" if target is None else target.type
        col.add("TAB007", f"FaceDefTransform faceSceneGraphNode is {what}; expected a Transform (D4)",
                tr.where("faceSceneGraphNode"))
    elif id(target) not in graph_ids:
        col.add("TAB007", "FaceDefTransform faceSceneGraphNode is not reachable from fdp.faceSceneGraph (D9)",
                tr.where("faceSceneGraphNode"))
    field_id = int(tr.get("fieldId"))
    if field_id not in (1, 2, 3):
        col.add("TAB008", f"fieldId {field_id} is not 1 (rotation), 2 (scale) or 3 (translation) (D4)",
                tr.where("fieldId"))
    elif field_id == 1:
        axis = np.asarray(tr.get("rotationDef"), float)[:3]
        if not np.any(axis):
            col.add("TAB008", "rotationDef axis is zero (D4)", tr.where("rotationDef"))


def check_coverage(by_key: dict[tuple[int, int], list[Node]], fdp: Node, col: Collector) -> None:
    """COV001 per item without a table, COV002 per partly covered group (D11)."""
    where = fdp.where("faceDefTables")
    low = {k[0] for k in by_key if k[0] >= 3}
    for g in spec.fap_groups():
        if g.number == 1:
            continue
        have = [f for f in g.fap_ids if f in low]
        missing = [f for f in g.fap_ids if f not in low]
        for f in missing:
            col.add("COV001", f"FAP {f} ({spec.fap(f).name}) has no FaceDefTables", where)
        if have and missing:
            col.add("COV002", f"FAP group {g.number} ({g.name}): {len(have)} of {len(g.fap_ids)} FAPs have tables "
                    f"(missing: {' '.join(map(str, missing))})", where)
    for fap_id, top, label in ((1, 14, "visemes"), (2, 6, "expressions")):
        have = [s for s in range(1, top + 1) if (fap_id, s) in by_key]
        missing = [s for s in range(1, top + 1) if (fap_id, s) not in by_key]
        name = (lambda s: spec.viseme(s).label) if fap_id == 1 else (lambda s: spec.expression(s).name)
        for s in missing:
            col.add("COV001", f"{label[:-1]} {s} ({name(s)}) has no FaceDefTables", where)
        if have and missing:
            col.add("COV002", f"FAP {fap_id}: {len(have)} of {top} {label} have tables (missing: "
                    f"{', '.join(f'{s} {name(s)}' for s in missing)})", where)


def _fan_triangles(polys: list[np.ndarray]) -> tuple[np.ndarray, int]:
    """(F, 3) int64 fan triangles of the polygons (grouped by polygon size; the checks do not depend on the
    order), and the number of degenerate polygons (fewer than 3 vertices, or a vertex twice) that give none;
    vectorised per polygon size (issue 20: validate speed)."""
    sizes = np.fromiter((len(p) for p in polys), np.int64, len(polys))
    parts, good = [], 0
    for n in np.unique(sizes).tolist():
        if n < 3:
            continue
        rows = np.stack([polys[i] for i in np.flatnonzero(sizes == n).tolist()])     # (P, n)
        srt = np.sort(rows, axis=1)
        r = rows[~(srt[:, 1:] == srt[:, :-1]).any(axis=1)]
        good += r.shape[0]
        t = np.empty((r.shape[0], n - 2, 3), np.int64)
        t[:, :, 0] = r[:, :1]
        t[:, :, 1] = r[:, 1:-1]
        t[:, :, 2] = r[:, 2:]
        parts.append(t.reshape(-1, 3))
    tri = np.concatenate(parts) if parts else np.zeros((0, 3), np.int64)
    return tri, len(polys) - good


def check_meshes(ifs_nodes: list[Node], col: Collector) -> None:
    """MSH001..MSH005 on each distinct IndexedFaceSet of the faceSceneGraph."""
    for k, ifs in enumerate(ifs_nodes):
        name = ifs.def_name or f"mesh{k}"
        pts = coord_points(ifs)
        n = len(pts)
        where = ifs.where("coordIndex")
        polys = polygons(ifs.get("coordIndex"))
        if not polys:
            continue
        flat = np.concatenate(polys)
        out = np.nonzero((flat < 0) | (flat >= n))[0]
        if len(out):
            col.add("MSH005", f"{name}: coordIndex value {flat[out[0]]} is outside 0..{n - 1}", where)
            continue
        tri, degenerate = _fan_triangles(polys)
        if len(tri):
            area = 0.5 * np.linalg.norm(np.cross(pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]]),
                                        axis=1)
            scale = max(float(np.ptp(pts, axis=0).max()), 1e-12)
            degenerate += int(np.count_nonzero(area <= 1e-12 * scale * scale))
        if degenerate:
            col.add("MSH001", f"{name}: {degenerate} degenerate faces", where)
        if len(tri):
            key = np.sort(tri, axis=1)
            uniq, counts = np.unique(key, axis=0, return_counts=True)
            dups = int((counts - 1).sum())
            if dups:
                col.add("MSH002", f"{name}: {dups} duplicate faces", where)
            # edges of the distinct faces (a duplicate face is reported once, as MSH002)
            edges = np.sort(np.concatenate([uniq[:, [0, 1]], uniq[:, [1, 2]], uniq[:, [2, 0]]]), axis=1)
            _, ecount = np.unique(edges, axis=0, return_counts=True)
            nm = int(np.count_nonzero(ecount > 2))
            if nm:
                col.add("MSH003", f"{name}: {nm} non-manifold edges (shared by more than two faces)", where)
        unused = n - len(np.unique(flat))
        if unused:
            col.add("MSH004", f"{name}: {unused} of {n} vertices are not used by any face", where)
