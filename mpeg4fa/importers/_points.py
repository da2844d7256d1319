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
                   off_surface: tuple[str, ...] = (), positions: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """(84, 3) feature points: ``direct`` labels at their vertices, ``positions`` as given, the others by their
    ``estimates`` rule in dependency order — ``("mean_points", labels, offset)`` / ``("mean_vertices", vertices,
    offset)`` (offset in mesh heights), ``("mirror", (label,), _)`` (mirrored about the midline of the
    unpaired points), ``("group", (group,), _)`` (mean of the group's known points) — each projected onto the
    surface unless listed in ``off_surface``.  Every label must be covered."""
    pts = np.full((spec.N_FEATURE_POINTS, 3), np.nan)
    for label, v in direct.items():
        pts[spec.fdp_index(label)] = V[v]
    for label, q in (positions or {}).items():
        pts[spec.fdp_index(label)] = q
    given = ~np.isnan(pts).any(axis=1)
    mids = [q.fdp_index for q in spec.feature_points() if not q.mirror and given[q.fdp_index]]
    x0 = float(np.median(pts[mids, 0])) if mids else float(V[:, 0].mean())
    height = float(np.ptp(V[:, 1]))
    pending = dict(estimates)
    while pending:
        progressed = False
        for label, (kind, refs, off) in list(pending.items()):
            if kind == "mirror":
                m = pts[spec.fdp_index(refs[0])]
                p = np.array([2 * x0 - m[0], m[1], m[2]])
            elif kind == "group":
                g = [r.fdp_index for r in spec.feature_points() if r.group == refs[0] and given[r.fdp_index]]
                p = pts[g].mean(axis=0) if g else V.mean(axis=0)
            else:
                ref = V[list(refs)] if kind == "mean_vertices" else np.array([pts[spec.fdp_index(r)] for r in refs])
                if np.isnan(ref).any():
                    continue
                p = ref.mean(axis=0) + height * np.asarray(off, float)
            pts[spec.fdp_index(label)] = p if label in off_surface else project(p[None], V, F)[0]
            del pending[label]
            progressed = True
        if not progressed:
            raise ValidationError(f"feature point estimates depend on missing points: {sorted(pending)}")
    missing = [spec.FEATURE_POINT_LABELS[i] for i in range(spec.N_FEATURE_POINTS) if np.isnan(pts[i]).any()]
    if missing:
        raise ValidationError(f"feature points neither mapped nor estimated: {' '.join(missing)}")
    return pts
