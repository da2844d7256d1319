"""Smooth per-vertex weights on a triangle mesh (libigl k-harmonic solves) and small mesh utilities.

Weights are (n,) float64 in 0..1: constrained vertices get their given values, the rest follow the surface
by a harmonic (k=1) or biharmonic (k=2) solve (``igl.harmonic``); k=2 results are clamped to 0..1.
"""

from __future__ import annotations

import numpy as np


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals, (n, 3)."""
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n = np.zeros_like(V)
    for k in range(3):
        np.add.at(n, F[:, k], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.maximum(ln, 1e-12)


def components(n_vertices: int, F: np.ndarray) -> np.ndarray:
    """Connected-component label per vertex (n,), labels ordered by first vertex."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    a = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_vertices, n_vertices))
    _, lab = connected_components(a, directed=False)
    # relabel by first occurrence for determinism
    _, first = np.unique(lab, return_index=True)
    order = np.argsort(np.argsort(first))
    return order[lab]


def harmonic(V: np.ndarray, F: np.ndarray, fixed: np.ndarray, values: np.ndarray, k: int = 2,
             active: np.ndarray | None = None) -> np.ndarray:
    """Solve for weights (n,) with ``w[fixed] = values``; vertices outside ``active`` (bool (n,)) get 0.

    Only faces whose three vertices are active take part; an active vertex in no such face keeps 0.
    """
    import igl

    n = len(V)
    w = np.zeros(n)
    if active is None:
        active = np.ones(n, bool)
    fmask = active[F].all(axis=1)
    Fa = F[fmask]
    if len(Fa) == 0:
        return w
    used = np.unique(Fa)
    remap = -np.ones(n, np.int64)
    remap[used] = np.arange(len(used))
    Vs = np.ascontiguousarray(V[used], dtype=np.float64)
    Fs = np.ascontiguousarray(remap[Fa], dtype=np.int64)
    fixed = np.asarray(fixed, np.int64)
    vals = np.asarray(values, np.float64)
    keep = remap[fixed] >= 0
    b = remap[fixed[keep]]
    bc = vals[keep]
    if len(b) == 0:
        return w
    b, uniq = np.unique(b, return_index=True)
    bc = bc[uniq]
    # every connected piece needs a constraint, or the solve is singular: pin unconstrained pieces to 0
    lab = components(len(Vs), Fs)
    has = np.zeros(lab.max() + 1, bool)
    has[lab[b]] = True
    extra = np.nonzero(~has[lab])[0]
    if len(extra):
        b = np.concatenate([b, extra])
        bc = np.concatenate([bc, np.zeros(len(extra))])
    if len(b) >= len(Vs):
        out = np.zeros(len(Vs))
        out[b] = bc
    else:
        out = igl.harmonic(Vs, Fs, b.astype(np.int64), bc.reshape(-1, 1).astype(np.float64), int(k))[:, 0]
    out = np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
    w[used] = np.clip(out, 0.0, 1.0)
    return w


def smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)
