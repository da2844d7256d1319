"""Camera framing from a face's feature points, and per-frame smooth normals (pure numpy, no OpenGL).

Coordinates are the Face frame (D9): +x the face's left, +y up, +z forward (out of the face, MPEG4-FBA.md
§4.2).  A front camera sits on +z looking along −z with +y up, so the face's left (+x) appears on the image's
right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: view name -> camera azimuth in degrees about the face's up axis, measured from the face's forward axis
#: towards its left (+x).  "profile" shows the face's left side.
VIEWS: dict[str, float] = {"front": 0.0, "three-quarter": 35.0, "profile": 90.0}

#: vertical field of view of the perspective camera, degrees (a long lens: little distortion).
VIEW_ANGLE = 20.0

#: fraction of the frame left free around the face's feature-point extent (each side).
MARGIN = 0.08


@dataclass(frozen=True)
class CameraSpec:
    """A camera: ``position``, ``focal_point``, ``view_up`` (3,) float64 in Face-frame model units;
    ``view_angle`` degrees (vertical); ``parallel_scale`` half-height of the view at the focal point (model
    units; used for orthographic rendering and reported for perspective)."""

    position: np.ndarray
    focal_point: np.ndarray
    view_up: np.ndarray
    view_angle: float
    parallel_scale: float

    @property
    def direction(self) -> np.ndarray:
        """(3,) unit vector from the camera towards the focal point."""
        d = self.focal_point - self.position
        return d / np.linalg.norm(d)

    @property
    def right(self) -> np.ndarray:
        """(3,) unit vector pointing to the image's right."""
        r = np.cross(self.direction, self.view_up)
        return r / np.linalg.norm(r)


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def face_axes(feature_points: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The face's (left, up, forward) unit axes (3,) each, from the eye centres 3.5 (left) and 3.6 (right).

    The left axis runs from the right eye to the left eye, so that a camera using ``up`` shows the eyes level
    even on a model whose head is rolled.  Without both eye points the Face frame's axes are returned.
    """
    from .. import spec

    ex, ey, ez = np.eye(3)
    if feature_points is None:
        return ex, ey, ez
    fp = np.asarray(feature_points, np.float64)
    left_eye, right_eye = fp[spec.fdp_index("3.5")], fp[spec.fdp_index("3.6")]
    if not (np.all(np.isfinite(left_eye)) and np.all(np.isfinite(right_eye))):
        return ex, ey, ez
    x = left_eye - right_eye
    x[2] = 0.0  # keep the view direction horizontal: correct roll (eyes level), not yaw
    if np.linalg.norm(x) < 1e-12:
        return ex, ey, ez
    x = _unit(x)
    z = _unit(np.cross(x, ey))
    y = np.cross(z, x)
    return x, y, z


def frame_camera(points: np.ndarray, feature_points: np.ndarray | None = None, view: str = "front",
                 aspect: float = 1.0, margin: float = MARGIN, view_angle: float = VIEW_ANGLE) -> CameraSpec:
    """Frame a camera on a face.

    points: (M, 3) points that must be in view: the finite feature points when the model has them (the
    face fills the frame), otherwise mesh points.  feature_points: (84, 3) neutral feature points (NaN rows
    missing) used for the eye axis (eyes level); may be None.  view: a key of :data:`VIEWS`.  aspect: image
    width / height.  Returns a :class:`CameraSpec`.
    """
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}: expected one of {', '.join(VIEWS)}")
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        raise ValueError("no finite points to frame the camera on")
    x, y, z = face_axes(feature_points)
    az = np.radians(VIEWS[view])
    toward_camera = np.cos(az) * z + np.sin(az) * x
    right = np.cross(-toward_camera, y)
    lo, hi = pts.min(0), pts.max(0)
    center = (lo + hi) / 2.0
    rel = pts - center
    half_w = float(np.abs(rel @ right).max())
    half_h = float(np.abs(rel @ y).max())
    depth = float((rel @ toward_camera).max())
    half = max(half_h, half_w / max(aspect, 1e-9), 1e-9) / (1.0 - 2.0 * margin)
    tan_half = np.tan(np.radians(view_angle) / 2.0)
    # Perspective: the nearest part of the face (depth in front of the centre) must fit as well.
    distance = half / tan_half + depth
    return CameraSpec(position=center + distance * toward_camera, focal_point=center, view_up=y,
                      view_angle=float(view_angle), parallel_scale=half)


class NormalsOperator:
    """Smooth vertex normals of a fixed triangulation: a cached sparse (N, F) vertex–triangle incidence
    matrix sums the triangles' area-weighted normals at each vertex (≈ 0.5 ms for 10k vertices)."""

    def __init__(self, faces: np.ndarray, n_points: int) -> None:
        from scipy.sparse import csr_matrix

        f = np.asarray(faces, np.int64)
        self.faces = f
        self._corners = np.ascontiguousarray(f.T)  # (3, F): gathers per coordinate are much faster
        rows = f.ravel()
        cols = np.repeat(np.arange(len(f)), 3)
        self.incidence = csr_matrix((np.ones(len(rows), np.float32), (rows, cols)), shape=(n_points, len(f)))

    def __call__(self, points: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Unit normals (N, 3) float32 of ``points`` (N, 3); written into ``out`` ((N, 3) float32, e.g. the
        memory behind a VTK normals array) when given.  Zero rows for unreferenced vertices."""
        p = np.asarray(points, np.float32)
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        i0, i1, i2 = self._corners
        ax, ay, az = x[i0], y[i0], z[i0]
        ux, uy, uz = x[i1] - ax, y[i1] - ay, z[i1] - az
        vx, vy, vz = x[i2] - ax, y[i2] - ay, z[i2] - az
        # u × v per triangle (length = 2 × area), component-wise: ~8x faster than np.cross on (F, 3)
        fn = np.stack([uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx], axis=1)
        n = np.asarray(self.incidence @ fn, np.float32)
        length = np.sqrt(np.einsum("ij,ij->i", n, n))[:, None]
        if out is None:
            np.divide(n, length, out=n, where=length > 0)
            return n
        np.divide(n, np.maximum(length, np.finfo(np.float32).tiny), out=out)  # zero rows stay zero
        return out


def vertex_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted smooth vertex normals.

    points: (N, 3) float; faces: (F, 3) int (ccw seen from outside).  Returns (N, 3) float32 unit normals
    (zero rows for unreferenced vertices).  Computed from the given points, so never stale.
    """
    p = np.asarray(points, np.float32)
    f = np.asarray(faces)
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])  # length = 2 × area
    n = np.zeros_like(p)
    idx = f.ravel()
    w = np.repeat(fn, 3, axis=0)
    for c in range(3):
        n[:, c] = np.bincount(idx, weights=w[:, c], minlength=len(p))
    length = np.linalg.norm(n, axis=1, keepdims=True)
    np.divide(n, length, out=n, where=length > 0)
    return n


def project(points: np.ndarray, cam: CameraSpec, width: int, height: int) -> np.ndarray:
    """Project (M, 3) points with a perspective ``cam`` to (M, 2) pixel coordinates (column, row; row 0 at
    the top) in a ``width`` × ``height`` image."""
    p = np.asarray(points, np.float64) - cam.position
    d, r, u = cam.direction, cam.right, cam.view_up
    depth = p @ d
    f = (height / 2.0) / np.tan(np.radians(cam.view_angle) / 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        col = width / 2.0 + f * (p @ r) / depth
        row = height / 2.0 - f * (p @ u) / depth
    return np.stack([col, row], axis=1)
