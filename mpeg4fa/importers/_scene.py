"""Build an MPEG-4 face scene (Face → FDP with featurePointsCoord, faceSceneGraph, FaceDefTables) from plain
arrays; shared by the importers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..scene.nodes import Node, Scene


@dataclass(eq=False)
class MeshPart:
    """One IndexedFaceSet: name (DEF), points (N, 3), faces (F, 3), colour (3,), optional texcoords (N, 2)."""

    name: str
    points: np.ndarray
    faces: np.ndarray
    color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    texcoords: np.ndarray | None = None


@dataclass(eq=False)
class MeshTable:
    """A FaceDefTables entry list for one FAP key: entries are (part index, borders (N,), indices (K,),
    displacements (K, N-1, 3)) — vertex-major per D2."""

    fap_id: int
    select: int = 1
    entries: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)


def face_scene(parts: list[MeshPart], points: np.ndarray, tables: list[MeshTable], source: str,
               info: list[str] | None = None) -> Scene:
    """A Scene with one Face.  ``points``: (84, 3) feature points in fdp_index order (D12)."""
    ifs_nodes = []
    shapes = []
    for p in parts:
        ifs = Node("IndexedFaceSet", {
            "coord": Node("Coordinate", {"point": np.asarray(p.points, float).reshape(-1, 3)}),
            "coordIndex": np.hstack([np.asarray(p.faces, np.int64).reshape(-1, 3),
                                     -np.ones((len(p.faces), 1), np.int64)]).ravel(),
            "creaseAngle": 1.5,
        }, def_name=p.name)
        if p.texcoords is not None:
            ifs.fields["texCoord"] = Node("TextureCoordinate", {"point": np.asarray(p.texcoords, float)})
        ifs_nodes.append(ifs)
        mat = Node("Material", {"diffuseColor": np.asarray(p.color, float)})
        shapes.append(Node("Shape", {"appearance": Node("Appearance", {"material": mat}), "geometry": ifs}))
    table_nodes = []
    for t in tables:
        meshes = []
        for part, borders, idx, disp in t.entries:
            meshes.append(Node("FaceDefMesh", {
                "faceSceneGraphNode": ifs_nodes[part],
                "intervalBorders": np.asarray(borders, np.int64),
                "coordIndex": np.asarray(idx, np.int64),
                "displacements": np.asarray(disp, float).reshape(-1, 3),
            }))
        fields = {"fapID": int(t.fap_id), "faceDefMesh": meshes}
        if t.fap_id in (1, 2):
            fields["highLevelSelect"] = int(t.select)
        table_nodes.append(Node("FaceDefTables", fields))
    fdp = Node("FDP", {
        "featurePointsCoord": Node("Coordinate", {"point": np.asarray(points, float).reshape(-1, 3)}),
        "faceSceneGraph": [Node("Group", {"children": shapes})],
        "faceDefTables": table_nodes,
    })
    roots = []
    if info:
        roots.append(Node("WorldInfo", {"title": "mpeg4fa import", "info": list(info)}))
    roots.append(Node("Face", {"fdp": fdp}, def_name="Face"))
    return Scene(roots=roots, source=source, format="vrml")
