"""Build Face scenes in code (importers, tests, benchmarks): small constructors of :class:`Node` trees.

The test fixtures made with them (the D1 example's feature points, ``synthetic_face``) are in
:mod:`mpeg4fa.testing.faces`.

>>> ifs = indexed_face_set([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0, 1, 2, -1], def_name="Jaw")
>>> scene = face_scene(feature_points=pts, tables=[face_def_tables(3, meshes=[
...     face_def_mesh(ifs, [0, 1000], [0], [[0, -0.001, 0]])])], graph=[transform([shape(ifs)], translation=(0, 1, 0))])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .nodes import Node, Scene


def coordinate(points: Any) -> Node:
    return Node("Coordinate", {"point": np.asarray(points, np.float64).reshape(-1, 3)})


def indexed_face_set(points: Any, coord_index: Sequence[int] | np.ndarray, def_name: str | None = None,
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


def face_def_mesh(ifs: Node, borders: Sequence[int] | np.ndarray, coord_index: Sequence[int] | np.ndarray, displacements: Any) -> Node:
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
