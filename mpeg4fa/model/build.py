"""Build Face scenes in code (tests, benchmarks, authoring): small constructors of :class:`Node` trees.

>>> ifs = indexed_face_set([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0, 1, 2, -1], def_name="Jaw")
>>> scene = face_scene(feature_points=pts, tables=[face_def_tables(3, meshes=[
...     face_def_mesh(ifs, [0, 1000], [0], [[0, -0.001, 0]])])], graph=[transform([shape(ifs)], translation=(0, 1, 0))])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..scene.nodes import Node, Scene


def coordinate(points: Any) -> Node:
    return Node("Coordinate", {"point": np.asarray(points, np.float64).reshape(-1, 3)})


def indexed_face_set(points: Any, coord_index: Sequence[int], def_name: str | None = None,
                     coord: Node | None = None, **fields: Any) -> Node:
    f = {"coord": coord if coord is not None else coordinate(points),
         "coordIndex": np.asarray(coord_index, np.int64)}
    f.update(fields)
    return Node("IndexedFaceSet", f, def_name=def_name)


def shape(geometry: Node, diffuse: Sequence[float] | None = None, def_name: str | None = None) -> Node:
    f: dict[str, Any] = {"geometry": geometry}
    if diffuse is not None:
        f["appearance"] = Node("Appearance", {"material": Node("Material", {
            "diffuseColor": np.asarray(diffuse, np.float64)})})
    return Node("Shape", f, def_name=def_name)


def transform(children: Sequence[Node], def_name: str | None = None, **fields: Any) -> Node:
    f: dict[str, Any] = {"children": list(children)}
    for k, v in fields.items():
        key = {"scale_orientation": "scaleOrientation"}.get(k, k)
        f[key] = np.asarray(v, np.float64)
    return Node("Transform", f, def_name=def_name)


def face_def_mesh(ifs: Node, borders: Sequence[int], coord_index: Sequence[int], displacements: Any) -> Node:
    return Node("FaceDefMesh", {"faceSceneGraphNode": ifs, "intervalBorders": np.asarray(borders, np.int64),
                                "coordIndex": np.asarray(coord_index, np.int64),
                                "displacements": np.asarray(displacements, np.float64).reshape(-1, 3)})


def face_def_transform(target: Node, field_id: int | None = None, rotation: Any = None, scale: Any = None,
                       translation: Any = None) -> Node:
    f: dict[str, Any] = {"faceSceneGraphNode": target}
    if field_id is not None:
        f["fieldId"] = int(field_id)
    if rotation is not None:
        f["rotationDef"] = np.asarray(rotation, np.float64)
    if scale is not None:
        f["scaleDef"] = np.asarray(scale, np.float64)
    if translation is not None:
        f["translationDef"] = np.asarray(translation, np.float64)
    return Node("FaceDefTransform", f)


def face_def_tables(fap_id: int, select: int | None = None, meshes: Sequence[Node] = (),
                    transforms: Sequence[Node] = ()) -> Node:
    f: dict[str, Any] = {"fapID": int(fap_id), "faceDefMesh": list(meshes), "faceDefTransform": list(transforms)}
    if select is not None:
        f["highLevelSelect"] = int(select)
    return Node("FaceDefTables", f)


def face_scene(feature_points: Any = None, tables: Sequence[Node] = (), graph: Sequence[Node] = (),
               fap: Node | None = None, fit: Node | None = None, source: str = "<code>",
               face_def: str | None = None) -> Scene:
    """A Scene with one Face { fdp FDP { featurePointsCoord, faceDefTables, faceSceneGraph } }."""
    fdp_fields: dict[str, Any] = {"faceDefTables": list(tables), "faceSceneGraph": list(graph)}
    if feature_points is not None:
        fdp_fields["featurePointsCoord"] = coordinate(feature_points)
    f: dict[str, Any] = {"fdp": Node("FDP", fdp_fields)}
    if fap is not None:
        f["fap"] = fap
    if fit is not None:
        f["fit"] = fit
    face = Node("Face", f, def_name=face_def)
    defs = {}
    if face_def:
        defs[face_def] = face
    return Scene(roots=[face], source=source, defs=defs)


def feature_points_array(points: dict[str, Any], n: int = 84, fill: float = 0.0) -> np.ndarray:
    """(n, 3) featurePointsCoord points in D12 order: label → position; the rest ``fill``."""
    from .. import spec

    out = np.full((n, 3), fill, np.float64)
    for label, p in points.items():
        i = spec.fdp_index(label)
        if i < n:
            out[i] = p
    return out


#: The feature points of DECISIONS.md D1's worked example (FAPU 16, 69, 51, 30, 50).
D1_POINTS: dict[str, tuple[float, float, float]] = {
    "3.1": (34.5, 108, 20), "3.3": (34.5, 92, 20), "3.5": (34.5, 100, 18), "3.6": (-34.5, 100, 18),
    "9.15": (0, 49, 30), "2.2": (0, 19, 28), "8.3": (25, 18, 25), "8.4": (-25, 18, 25),
}


def synthetic_face(n_vertices: int = 10_000, faps: Sequence[int] = tuple(range(3, 69)), intervals: int = 4,
                   region: float = 0.1, seed: int = 0, source: str = "<synthetic>") -> Scene:
    """A benchmark/test face: one IndexedFaceSet grid of ``n_vertices`` points (row order, so index locality
    follows space), the D1 feature points, and one FaceDefTables per FAP in ``faps`` whose FaceDefMesh moves
    the ``region`` fraction of vertices nearest a random centre with ``intervals`` intervals (borders
    −2k, −k, 0, k, 2k style, one border 0, D2).  Deterministic for a seed."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n_vertices)))
    ii = np.arange(n_vertices)
    pts = np.stack([ii % side, ii // side, np.zeros(n_vertices)], axis=1).astype(np.float64)
    pts[:, 2] = np.sin(pts[:, 0] / side * np.pi) * 5.0
    quads = []
    for r in range(side - 1):
        for c in range(side - 1):
            a = r * side + c
            if a + side + 1 < n_vertices:
                quads.extend([a, a + 1, a + side + 1, a + side, -1])
    ifs = indexed_face_set(pts, quads, def_name="Skin")
    k = max(1, int(region * n_vertices))
    tables = []
    n_neg = intervals // 2
    for f in faps:
        centre = pts[rng.integers(n_vertices), :2]
        d2 = np.sum((pts[:, :2] - centre) ** 2, axis=1)
        idx = np.sort(np.argpartition(d2, k - 1)[:k])
        step = int(rng.integers(50, 400))
        borders = [step * (j - n_neg) for j in range(intervals + 1)]
        disp = rng.normal(0.0, 0.01, size=(k * intervals, 3))
        tables.append(face_def_tables(f, meshes=[face_def_mesh(ifs, borders, idx, disp)]))
    return face_scene(feature_points_array(D1_POINTS), tables, [shape(ifs)], source=source)
