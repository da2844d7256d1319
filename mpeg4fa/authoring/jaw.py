"""open_jaw (FAP 3) and the lower teeth: the chin skin is kept in front of the teeth the Jaw Transform carries.

MPEG-4 has FAP 3 rotate the jaw without moving the lip contour, so the skin between the held lower lip and the
chin stretches over the lowered incisors; :func:`jaw_clearance` measures, at every interval border (D2), how far
the skin falls behind the teeth and pushes it out by that much as a smooth bump (``kinds/jaw_rotate.py``
adds it to the skin table, linearly between the borders as the table stores it, D3).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .builder import EffectBuilder

#: radius (model units) of the smooth bump by which open_jaw pushes the chin skin out over the lower teeth
JAW_PUSH_RADIUS = 9.0
#: ... scaled by this (the bump's linear interpolation between skin vertices stays above what is missing)
JAW_PUSH_SAFETY = 1.15


def interp_rows(a: float, bx: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Rows (N, K) given at the sorted abscissae ``bx`` (N,), linearly interpolated (and extended) at ``a``."""
    k = int(np.clip(np.searchsorted(bx, a) - 1, 0, len(bx) - 2))
    t = (a - bx[k]) / (bx[k + 1] - bx[k])
    return rows[k] + t * (rows[k + 1] - rows[k])


def jaw_clearance(eb: EffectBuilder, w: np.ndarray, rigid: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
                  borders: tuple[int, ...], clearance: float) -> np.ndarray:
    """(N, n) forward (+z) push of the skin at the interval borders of open_jaw that keeps the chin and
    lower-lip skin at least ``clearance`` (model units; less where the neutral face has less) in front of
    the lower teeth carried by the Jaw Transform.  The lip contour stays (it has weight 0, MPEG-4: FAP 3
    does not move it), so the skin between lip and chin stretches over the teeth; where the concave
    labiomental fold would sink behind the incisors the skin is pushed out by what is missing, measured
    along a ray from the front through every tooth vertex and spread as a smooth bump (radius
    ``JAW_PUSH_RADIUS``) over the outer skin, so no dent or crease forms.  Zero without lower teeth."""
    import igl

    g = eb.g
    unit = eb.unit[3]
    out = np.zeros((len(borders), g.n))
    teeth = [p for p in eb.rig.parts if p.group == "jaw" and p.role == "teeth_lower"]
    if not teeth:
        return out
    T0 = np.asarray(teeth[0].vertices, np.float64)
    lo, hi = T0.min(axis=0), T0.max(axis=0)
    reach = abs(hi[1] - lo[1]) + 0.8 * eb.fapu["MNS0"] * max(borders) / 1024.0 + JAW_PUSH_RADIUS
    cand = (g.main & ~g.interior & (g.normals[:, 2] > 0.2) & (np.abs(g.V[:, 0]) < max(-lo[0], hi[0]) + 5.0)
            & (g.V[:, 1] < hi[1] + JAW_PUSH_RADIUS) & (g.V[:, 1] > lo[1] - reach) & (g.V[:, 2] > lo[2]))
    ci = np.nonzero(cand)[0]
    F = np.asarray(g.F, np.int64)
    top = float(np.max(g.V[:, 2])) + 10.0
    back = np.array([0.0, 0.0, -1.0])

    def skin_z(S: np.ndarray, P: np.ndarray) -> np.ndarray:
        """z of the front-most skin (vertices S) along a ray from the front through each point of P."""
        z = np.full(len(P), -np.inf)
        for k, v in enumerate(P):
            # (all hits: with first=True igl 2.5 returns an uninitialised hit when the ray misses)
            h = igl.ray_mesh_intersect(np.array([v[0], v[1], top]), back, S, F, False)
            if h:
                z[k] = top - min(float(x[1]) for x in h)
        return z

    front = T0[:, 2] > lo[2] + 0.5 * (hi[2] - lo[2])          # the incisor and canine part of the arch
    ti = np.nonzero(front)[0]
    need = np.minimum(skin_z(g.V, T0[ti]) - T0[ti, 2], clearance)     # the neutral face's clearance
    R = JAW_PUSH_RADIUS
    for j, b in enumerate(borders):
        if b == 0:
            continue
        a = b * unit
        S = g.V + rigid(a, g.V, w)
        T = T0[ti] + rigid(a, T0[ti], np.ones(len(ti)))
        deficit = need - (skin_z(S, T) - T[:, 2])
        dj = np.nonzero(np.isfinite(deficit) & (deficit > 1e-6))[0]
        if len(dj) == 0:
            continue
        hit = T[dj].copy()
        hit[:, 2] += need[dj] - deficit[dj]                       # where the ray meets the skin
        d = np.linalg.norm(S[ci][:, None, :] - hit[None, :, :], axis=2)
        kern = np.clip(1.0 - (d / R) ** 2, 0.0, None) ** 2
        out[j, ci] = JAW_PUSH_SAFETY * np.max(kern * deficit[dj][None, :], axis=1)
    return out
