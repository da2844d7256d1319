"""Decimate a face scene's main mesh and remap its FaceDefTables (``mpeg4fa simplify``).

The largest IndexedFaceSet of the Face's faceSceneGraph (the skin) is decimated with fast-simplification; the
collapse replay gives the old → new vertex map.  Every new vertex takes the table rows (and colour) of the
nearest original vertex that collapsed into it; a vertex that carries a feature point keeps that point's
exact position and rows, so the feature points stay on the mesh and move exactly as in the full model.
``uv=True`` adds an xatlas atlas as ``texCoord``/``texCoordIndex`` (coordinate indices stay canonical).
"""

from __future__ import annotations

import copy

import numpy as np

from ..errors import ValidationError
from ..scene.nodes import Node, Scene


def _face_fdp(scene: Scene) -> Node:
    faces = scene.find("Face")
    if not faces:
        raise ValidationError("the scene has no Face node", source=scene.source)
    fdp = faces[0].get("fdp")
    if fdp is None:
        raise ValidationError("the Face node has no FDP", source=scene.source)
    return fdp


def _graph_ifs(fdp: Node) -> list[Node]:
    out, seen = [], set()
    stack = list(reversed(fdp.get("faceSceneGraph") or []))
    while stack:
        n = stack.pop()
        if n is None:
            continue
        if n.type == "IndexedFaceSet" and id(n) not in seen:
            seen.add(id(n))
            out.append(n)
        kids = list(n.children())
        stack.extend(reversed(kids))
    return out


def _triangles(ifs: Node, n_points: int) -> np.ndarray:
    ci = np.asarray(ifs.get("coordIndex"), np.int64)
    tris: list[tuple[int, int, int]] = []
    poly: list[int] = []
    for v in ci.tolist() + [-1]:
        if v < 0:
            for k in range(1, len(poly) - 1):
                tris.append((poly[0], poly[k], poly[k + 1]))
            poly = []
        else:
            if v >= n_points:
                raise ValidationError(f"coordIndex {v} is outside 0..{n_points - 1}")
            poly.append(v)
    return np.asarray(tris, np.int64).reshape(-1, 3)


def simplify_scene(scene: Scene, target: int, uv: bool = False) -> Scene:
    """A copy of ``scene`` whose largest face mesh has about ``target`` vertices, tables remapped.

    ``target``: wanted vertex count of that mesh (> 3).  Other meshes, Transforms, feature points and
    FaceDefTransforms are unchanged."""
    import fast_simplification

    if target < 4:
        raise ValidationError(f"--target {target} is too small (at least 4 vertices)")
    if scene.protos:  # PROTOs for the Face, FDP or tables: work on the expanded copy (issue #29)
        from ..scene import expand_protos

        sc = expand_protos(scene)
    else:
        sc = copy.deepcopy(scene)
    fdp = _face_fdp(sc)
    ifs_list = [n for n in _graph_ifs(fdp) if n.get("coord") is not None]
    if not ifs_list:
        raise ValidationError("the faceSceneGraph has no IndexedFaceSet with coordinates", source=sc.source)
    skin = max(ifs_list, key=lambda n: len(n.get("coord").get("point")))
    coord = skin.get("coord")
    V = np.asarray(coord.get("point"), np.float64)
    F = _triangles(skin, len(V))
    if target >= len(V):
        return sc
    # target faces: keep the face/vertex ratio of the mesh
    ratio = len(F) / max(len(V), 1)
    t_faces = int(max(4, min(len(F) - 1, round(target * ratio))))
    Vs, Fs, coll = fast_simplification.simplify(V, F, target_count=t_faces, return_collapses=True)
    _, _, old_to_new = fast_simplification.replay_simplification(V, F, coll)
    Vs = np.asarray(Vs, np.float64).copy()
    Fs = np.asarray(Fs, np.int64)
    old_to_new = np.asarray(old_to_new, np.int64)
    n_new = len(Vs)
    valid = (old_to_new >= 0) & (old_to_new < n_new)
    # representative original vertex per new vertex: the nearest one that collapsed into it
    dist = np.full(len(V), np.inf)
    dist[valid] = np.linalg.norm(V[valid] - Vs[old_to_new[valid]], axis=1)
    rep = np.full(n_new, -1, np.int64)
    order = np.lexsort((dist, np.where(valid, old_to_new, n_new)))
    for i in order:
        j = old_to_new[i] if valid[i] else -1
        if j >= 0 and rep[j] < 0:
            rep[j] = i
    if (rep < 0).any():
        from scipy.spatial import cKDTree

        miss = np.nonzero(rep < 0)[0]
        rep[miss] = cKDTree(V).query(Vs[miss])[1]
    # feature points on this mesh keep their exact position and table rows
    fpc = fdp.get("featurePointsCoord")
    if fpc is not None:
        P = np.asarray(fpc.get("point"), np.float64)
        from scipy.spatial import cKDTree

        d, i = cKDTree(V).query(P)
        claimed: dict[int, int] = {}
        tree_new = cKDTree(Vs)
        for k in np.nonzero(d < 1e-6)[0]:
            j = int(old_to_new[i[k]]) if valid[i[k]] else -1
            if j < 0 or (j in claimed and claimed[j] != i[k]):
                # two feature points collapsed into one vertex: the next free vertex nearby takes this one
                _, cand = tree_new.query(V[i[k]], k=min(12, n_new))
                free = [int(c) for c in np.atleast_1d(cand) if int(c) not in claimed]
                if not free:
                    continue
                j = free[0]
            claimed[j] = int(i[k])
            Vs[j] = V[i[k]]
            rep[j] = i[k]
    # remap tables that target this IndexedFaceSet
    for tab in fdp.get("faceDefTables") or []:
        for fdm in tab.get("faceDefMesh") or []:
            target = fdm.get("faceSceneGraphNode")
            if target is not None and target.type == "Shape":  # the BIFS-typed form (D18 rule 2)
                target = target.get("geometry")
            if target is not skin:
                continue
            borders = np.asarray(fdm.get("intervalBorders"), np.int64)
            n_int = max(len(borders) - 1, 1)
            idx = np.asarray(fdm.get("coordIndex"), np.int64)
            D = np.asarray(fdm.get("displacements"), np.float64).reshape(-1, n_int, 3)
            dense = np.zeros((len(V), n_int, 3))
            dense[idx] = D
            newD = dense[rep]
            keep = np.abs(newD).reshape(n_new, -1).max(axis=1) > 0
            fdm.fields["coordIndex"] = np.nonzero(keep)[0].astype(np.int64)
            fdm.fields["displacements"] = newD[keep].reshape(-1, 3)
    coord.fields["point"] = Vs
    skin.fields["coordIndex"] = np.column_stack([Fs, -np.ones(len(Fs), np.int64)]).ravel()
    col = skin.get("color")
    ci = skin.fields.get("colorIndex")
    if col is not None and (ci is None or len(np.asarray(ci)) == 0):
        c = np.asarray(col.get("color"), np.float64)
        if len(c) == len(V):
            skin.fields["color"] = Node("Color", {"color": c[rep]})
    for key in ("normal", "normalIndex", "texCoord", "texCoordIndex", "colorIndex"):
        skin.fields.pop(key, None)
    if uv:
        import xatlas

        vmap, tidx, uvs = xatlas.parametrize(Vs.astype(np.float32), Fs.astype(np.uint32))
        skin.fields["texCoord"] = Node("TextureCoordinate", {"point": np.round(np.asarray(uvs, np.float64), 6)})
        skin.fields["texCoordIndex"] = np.column_stack(
            [np.asarray(tidx, np.int64), -np.ones(len(tidx), np.int64)]).ravel()
    return sc
