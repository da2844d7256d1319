"""Build an MPEG-4 face scene (Face → FDP with featurePointsCoord, faceSceneGraph, FaceDefTables) from plain
arrays; shared by the importers."""

from __future__ import annotations

from dataclasses import dataclass, field

from typing import Any

import numpy as np

from ..scene import build as B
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
    """A Scene with one Face (built with :mod:`mpeg4fa.scene.build`).  ``points``: (84, 3) feature points in
    fdp_index order (D12)."""
    ifs_nodes = []
    shapes = []
    for p in parts:
        coord_index = np.hstack([np.asarray(p.faces, np.int64).reshape(-1, 3),
                                 -np.ones((len(p.faces), 1), np.int64)]).ravel()
        extra: dict[str, Any] = {"creaseAngle": 1.5}
        if p.texcoords is not None:
            extra["texCoord"] = Node("TextureCoordinate", {"point": np.asarray(p.texcoords, float)})
        ifs = B.indexed_face_set(p.points, coord_index, def_name=p.name, **extra)
        ifs_nodes.append(ifs)
        shapes.append(B.shape(ifs, diffuse=p.color))
    table_nodes = [
        B.face_def_tables(t.fap_id, t.select if t.fap_id in (1, 2) else None,
                          meshes=[B.face_def_mesh(ifs_nodes[part], borders, idx, disp)
                                  for part, borders, idx, disp in t.entries])
        for t in tables]
    scene = B.face_scene(points, table_nodes, [Node("Group", {"children": shapes})], source=source,
                         face_def="Face")
    if info:
        scene.roots.insert(0, Node("WorldInfo", {"title": "mpeg4fa import", "info": list(info)}))
    return scene
