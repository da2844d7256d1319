"""Face scenes made in code for tests and benchmarks: the D1 worked example's feature points and
:func:`synthetic_face`, a grid face of any size with one FaceDefTables per FAP.

The node builders of :mod:`mpeg4fa.scene.build` (``face_scene``, ``indexed_face_set``, ``face_def_mesh``, ...)
are re-exported so that a test imports what it builds a scene with from one place.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..scene.build import (coordinate, face_def_mesh, face_def_tables, face_def_transform, face_scene,  # noqa: F401
                           feature_points_array, indexed_face_set, shape, transform)
from ..scene.nodes import Scene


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
