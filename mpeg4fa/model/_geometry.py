"""Rotation and VRML97 Transform arithmetic (vectorised over frames).

Conventions: matrices act on column vectors (MPEG4-FBA.md §4.2); quaternions are (x, y, z, w) with the
Hamilton product, so ``quat_mul(q1, q2)`` is the rotation ``R(q1) · R(q2)`` (D4's composition order).
"""

from __future__ import annotations

import numpy as np


def axis_angle_to_quat(axis: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    """Quaternion(s) (..., 4) xyzw of a rotation by ``angle`` radians (scalar or (T,)) about ``axis`` (3,)
    (normalised here; a zero axis gives the identity, callers refuse it where D4 says so)."""
    axis = np.asarray(axis, dtype=np.float64)
    n = float(np.linalg.norm(axis))
    angle = np.asarray(angle, dtype=np.float64)
    half = 0.5 * angle
    out = np.empty(angle.shape + (4,), dtype=np.float64)
    if n == 0.0:
        out[...] = (0.0, 0.0, 0.0, 1.0)
        return out
    s = np.sin(half) / n
    out[..., 0] = axis[0] * s
    out[..., 1] = axis[1] * s
    out[..., 2] = axis[2] * s
    out[..., 3] = np.cos(half)
    return out


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of (..., 4) xyzw quaternions (broadcasting): R(a ⊗ b) = R(a) · R(b)."""
    ax, ay, az, aw = (a[..., i] for i in range(4))
    bx, by, bz, bw = (b[..., i] for i in range(4))
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of (..., 4) xyzw quaternions (normalised here)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = (q[..., i] for i in range(4))
    m = np.empty(q.shape[:-1] + (3, 3), dtype=np.float64)
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def axis_angle_to_matrix(rot: np.ndarray) -> np.ndarray:
    """(3, 3) matrix of a VRML SFRotation (4,) axis x y z, angle (radians)."""
    return quat_to_matrix(axis_angle_to_quat(rot[:3], float(rot[3])))


def trs_affine(translation: np.ndarray, rotation_q: np.ndarray, scale: np.ndarray, center: np.ndarray,
               scale_orientation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear part (..., 3, 3) and offset (..., 3) of the VRML97 matrix T·C·R·SR·S·SR⁻¹·C⁻¹ (D4, D9).

    translation (..., 3), rotation_q (..., 4) xyzw, scale (..., 3); center (3,), scale_orientation (4,)
    axis-angle are static.  A point p maps to ``linear @ p + offset``.
    """
    r = quat_to_matrix(rotation_q)
    sr = axis_angle_to_matrix(np.asarray(scale_orientation, dtype=np.float64))
    # SR · S · SR⁻¹
    s_mat = (sr * np.asarray(scale)[..., None, :]) @ sr.T
    lin = r @ s_mat
    c = np.asarray(center, dtype=np.float64)
    offset = np.asarray(translation) + c - lin @ c
    return lin, offset


def compose(outer: tuple[np.ndarray, np.ndarray], inner: tuple[np.ndarray, np.ndarray]
            ) -> tuple[np.ndarray, np.ndarray]:
    """Affine composition outer ∘ inner of (linear (...,3,3), offset (...,3)) pairs."""
    lo, oo = outer
    li, oi = inner
    return lo @ li, (lo @ oi[..., None])[..., 0] + oo
