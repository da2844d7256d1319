"""Signed distance field primitives and a narrow-band contourer (used to shape the default head).

All functions take points ``p`` as an ``(n, 3)`` float64 array in model units (millimetres for the default
model) and return ``(n,)`` float64 approximate signed distances (negative inside).  The ellipsoid distance is
the usual first-order approximation, so fields are only distance-like near their surface; the contourer allows
for that with a generous band.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Field = Callable[[np.ndarray], np.ndarray]


def ellipsoid(p: np.ndarray, c, r) -> np.ndarray:
    """Approximate distance to the ellipsoid with centre ``c`` (3,) and radii ``r`` (3,)."""
    q = (p - np.asarray(c, float)) / np.asarray(r, float)
    k0 = np.sqrt(np.einsum("ij,ij->i", q, q))
    q2 = q / np.asarray(r, float)
    k1 = np.sqrt(np.einsum("ij,ij->i", q2, q2))
    k1 = np.maximum(k1, 1e-12)
    return k0 * (k0 - 1.0) / k1


def sphere(p: np.ndarray, c, r: float) -> np.ndarray:
    d = p - np.asarray(c, float)
    return np.sqrt(np.einsum("ij,ij->i", d, d)) - r


def capsule(p: np.ndarray, a, b, r: float) -> np.ndarray:
    """Distance to the segment a–b inflated by radius r."""
    a = np.asarray(a, float)
    ba = np.asarray(b, float) - a
    pa = p - a
    h = np.clip(pa @ ba / float(ba @ ba), 0.0, 1.0)
    d = pa - h[:, None] * ba
    return np.sqrt(np.einsum("ij,ij->i", d, d)) - r


def round_box(p: np.ndarray, c, half, r: float) -> np.ndarray:
    """Distance to an axis-aligned box (centre c, half sizes ``half``) with edges rounded by r."""
    q = np.abs(p - np.asarray(c, float)) - (np.asarray(half, float) - r)
    outside = np.sqrt(np.einsum("ij,ij->i", np.maximum(q, 0), np.maximum(q, 0)))
    return outside + np.minimum(q.max(axis=1), 0.0) - r


def smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth minimum (smooth union) with blend radius k."""
    if k <= 0:
        return np.minimum(a, b)
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1 - h) + a * h - k * h * (1 - h)


def smax(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Smooth maximum (smooth intersection)."""
    return -smin(-a, -b, k)


def subtract(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Smoothly carve field b out of field a."""
    return smax(a, -b, k)


def contour(field: Field, lo, hi, h: float, *, coarse: int = 4, band: float = 3.0,
            chunk: int = 400_000) -> tuple[np.ndarray, np.ndarray]:
    """Zero level set of ``field`` on the box lo..hi (model units) with voxel size ``h``.

    The field is evaluated on a coarse grid (``coarse`` × h), upsampled, and re-evaluated exactly only where
    the upsampled value is within ``band`` coarse voxels of zero.  Returns vertices (n, 3) float64 and
    triangles (m, 3) int64 from VTK's flying edges.
    """
    import pyvista as pv
    from scipy import ndimage

    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    n = np.ceil((hi - lo) / h).astype(int) + 1
    hc = h * coarse
    nc = np.ceil((hi - lo) / hc).astype(int) + 2
    axes_c = [lo[i] + hc * np.arange(nc[i]) for i in range(3)]
    gc = np.stack(np.meshgrid(*axes_c, indexing="ij"), axis=-1).reshape(-1, 3)
    vc = _eval(field, gc, chunk).reshape(nc)
    # fine grid coordinates in coarse-index units
    coords = [np.arange(n[i]) * h / hc for i in range(3)]
    mesh = np.meshgrid(*coords, indexing="ij")
    fine = ndimage.map_coordinates(vc, mesh, order=1, mode="nearest")
    near = np.abs(fine) < band * hc
    idx = np.nonzero(near)
    pts = np.stack([lo[i] + h * idx[i] for i in range(3)], axis=1)
    fine[idx] = _eval(field, pts, chunk)
    grid = pv.ImageData(dimensions=tuple(int(v) for v in n), spacing=(h, h, h), origin=tuple(lo))
    grid.point_data["d"] = fine.ravel(order="F")
    surf = grid.contour([0.0], scalars="d", method="flying_edges")
    surf = surf.triangulate().clean()
    verts = np.asarray(surf.points, dtype=np.float64)
    faces = np.asarray(surf.faces).reshape(-1, 4)[:, 1:].astype(np.int64)
    return verts, faces


def _eval(field: Field, pts: np.ndarray, chunk: int) -> np.ndarray:
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        out[s:s + chunk] = field(pts[s:s + chunk])
    return out
