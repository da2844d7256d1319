"""Feature points from a vertex map plus geometric estimates (shared by the importers)."""

from __future__ import annotations

import numpy as np

from .. import spec
from ..errors import ValidationError

#: an estimate: ("mean_vertices", vertex indices, offset) or ("mean_points", FP labels, offset); the offset is
#: in units of the mesh's height.
Estimate = tuple[str, tuple, tuple[float, float, float]]


def project(points: np.ndarray, V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n, 3) closest points on the triangle mesh (V, F) to ``points``."""
    import igl

    _, _, C = igl.point_mesh_squared_distance(np.ascontiguousarray(points, float), np.ascontiguousarray(V, float),
                                              np.ascontiguousarray(F, np.int64))
    return np.asarray(C)


def resolve_points(V: np.ndarray, F: np.ndarray, direct: dict[str, int], estimates: dict[str, Estimate],
                   off_surface: tuple[str, ...] = ()) -> np.ndarray:
    """(84, 3) feature points: ``direct`` labels at their vertices, the others estimated (in dependency order)
    and projected onto the surface unless listed in ``off_surface``.  Every label must be covered."""
    height = float(np.ptp(V[:, 1]))
    pts = np.full((spec.N_FEATURE_POINTS, 3), np.nan)
    for label, v in direct.items():
        pts[spec.fdp_index(label)] = V[v]
    pending = dict(estimates)
    while pending:
        progressed = False
        for label, (kind, refs, off) in list(pending.items()):
            if kind == "mean_vertices":
                base = V[list(refs)].mean(axis=0)
            else:
                ref = np.array([pts[spec.fdp_index(r)] for r in refs])
                if np.isnan(ref).any():
                    continue
                base = ref.mean(axis=0)
            p = base + height * np.asarray(off, float)
            if label not in off_surface:
                p = project(p[None], V, F)[0]
            pts[spec.fdp_index(label)] = p
            del pending[label]
            progressed = True
        if not progressed:
            raise ValidationError(f"feature point estimates depend on missing points: {sorted(pending)}")
    missing = [spec.FEATURE_POINT_LABELS[i] for i in range(spec.N_FEATURE_POINTS) if np.isnan(pts[i]).any()]
    if missing:
        raise ValidationError(f"feature points neither mapped nor estimated: {' '.join(missing)}")
    return pts
