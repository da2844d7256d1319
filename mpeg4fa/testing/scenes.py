"""Synthetic face scenes for benchmarks and tests (written by code, deterministic for a seed).

:func:`big_face_text` makes a VRML97 face with an ``n×n`` vertex grid mesh (GPAC's measured face has
19,881 = 141² vertices), a full 84-point FDP and ``n_tables`` FaceDefTables with FaceDefMesh displacements,
formatted the way exporters write numbers (``%.6g``).
"""

from __future__ import annotations

import numpy as np


def _fmt_rows(a: np.ndarray, fmt: str) -> str:
    """Rows joined by ", " (VRML MF style); a: (n, k)."""
    k = a.shape[1]
    row = " ".join([fmt] * k)
    return ",\n      ".join(row % tuple(r) for r in a.tolist())


def grid_mesh(side: int) -> tuple[np.ndarray, np.ndarray]:
    """(side², 3) float64 points on a bumped grid and (2·(side−1)², 3) int64 triangles."""
    u = np.linspace(-60.0, 60.0, side)
    x, y = np.meshgrid(u, u * 1.2)
    z = 40.0 * np.exp(-(x ** 2 + y ** 2) / 3000.0)
    pts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange(side * side).reshape(side, side)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    tris = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return pts, tris


def big_face_text(side: int = 141, n_tables: int = 10, verts_per_table: int = 2000, n_intervals: int = 3,
                  seed: int = 0) -> str:
    """VRML97 text of a face scene: ``side²`` vertices, ``n_tables`` FaceDefTables (FAPs 3, 4, ...)."""
    rng = np.random.default_rng(seed)
    pts, tris = grid_mesh(side)
    fp = rng.uniform(-50, 50, (84, 3))
    coord_index = np.column_stack([tris, -np.ones(len(tris), np.int64)])
    out = ["#VRML V2.0 utf8", "# synthetic face (mpeg4fa.testing.scenes)", "DEF FACE Face {", " fdp FDP {",
           "  featurePointsCoord Coordinate { point [", "      " + _fmt_rows(fp, "%.6g"), "  ] }",
           "  faceDefTables ["]
    borders = " ".join(str(b) for b in range(-(n_intervals // 2) * 100, (n_intervals - n_intervals // 2) * 100 + 1,
                                             100))
    n_pts = len(pts)
    for t in range(n_tables):
        verts = np.sort(rng.choice(n_pts, size=min(verts_per_table, n_pts), replace=False))
        disp = rng.normal(0, 0.01, (len(verts) * n_intervals, 3))
        mesh = ("faceSceneGraphNode DEF Skin IndexedFaceSet {\n     coord Coordinate { point [\n      "
                + _fmt_rows(pts, "%.6g") + " ] }\n     coordIndex [\n      "
                + _fmt_rows(coord_index, "%d") + " ] }") if t == 0 else "faceSceneGraphNode USE Skin"
        out.append(f"   FaceDefTables {{ fapID {3 + t} faceDefMesh [ FaceDefMesh {{\n    {mesh}\n"
                   f"    intervalBorders [ {borders} ]\n    coordIndex [ "
                   + " ".join(map(str, verts.tolist())) + " ]\n    displacements [\n      "
                   + _fmt_rows(disp, "%.6g") + " ] } ] }")
    out += ["  ]", "  faceSceneGraph [ Transform { children [ Shape {",
            "   appearance Appearance { material Material { diffuseColor 0.9 0.7 0.6 } }",
            "   geometry USE Skin } ] } ]", " }", "}", ""]
    return "\n".join(out)
