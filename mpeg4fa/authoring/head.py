"""The default head's shape: an implicit skin surface plus generated parts (eyes, lids, teeth, tongue).

Model units are millimetres; +x is the face's left, +y up, +z forward (MPEG4-FBA.md §4.2).  Everything here is
deterministic: no random numbers, fixed grids, fixed parameter tables.

The skin is the zero level set of a smooth union of ellipsoids and capsules (see ``skin_field``), carved with
eye sockets, an almond eye opening, nostrils and a mouth slit of constant thickness leading to a mouth cavity
(MODEL-NOTES.md).  The eyelids are generated shells with explicit margin rows, lying inside the socket between
the eyeball and the socket wall, so that they slide over the eyeball and meet along a clean line.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import sdf

# ----------------------------------------------------------------------------------------------------------
# Proportions (mm).  Feature-point targets in ``feature_point_targets`` are derived from these.

EYE_X = 31.5          # half the pupil distance: ES0 = 63
EYE_Y = 0.0
EYE_Z = 68.0
R_EYE = 12.0          # eyeball radius
R_IRIS = 6.0          # iris radius: IRISD0 = 12 (lids tangent to the iris, D1)
R_PUPIL = 2.0         # one third of the iris diameter (MPEG4-FBA.md §4.3)
R_CAVITY = 13.9       # socket radius (eyeball + room for the lid shells)
R_LID_IN_UP, R_LID_OUT_UP = 12.55, 13.45     # upper lid shell radii
R_LID_IN_LO, R_LID_OUT_LO = 12.45, 13.3      # lower lid shell radii (inside the upper one)
R_LIDMASS = 16.2      # the brow/cheek mass around the socket
ALMOND_W, ALMOND_H = 11.4, 7.5   # half width / half height of the skin opening (front view)

MOUTH_Y = -82.0       # lip line
MOUTH_GAP = 1.1       # half height of the lip slit
MOUTH_HALF_W = 23.5   # inner lip corner x (before rounding)
LIP_Z = 100.0         # centre of the slit box (depth)


def eye_centre(side: int) -> np.ndarray:
    """Eyeball centre; side = +1 for the face's left eye (+x), −1 for the right."""
    return np.array([side * EYE_X, EYE_Y, EYE_Z])


def _almond(p: np.ndarray, side: int) -> np.ndarray:
    """The eye-opening cutter: a lens in the x–y plane, extruded forward from the eye centre."""
    c = eye_centre(side)
    x = (p[:, 0] - c[0]) * side          # + towards the outer corner
    y = p[:, 1] - c[1] - 0.06 * x        # slight upward tilt at the outer corner
    rr = (ALMOND_W ** 2 + ALMOND_H ** 2) / (2 * ALMOND_H)
    off = rr - ALMOND_H
    d1 = np.hypot(x, y + off) - rr
    d2 = np.hypot(x, y - off) - rr
    lens = np.maximum(d1, d2)
    front = c[2] - p[:, 2]               # < 0 in front of the eye centre
    return np.maximum(lens, front)


def _rot_y(p: np.ndarray, c, ang: float) -> np.ndarray:
    """Points rotated by ``ang`` (radians) about the vertical axis through ``c``."""
    c = np.asarray(c, float)
    q = p - c
    ca, sa = np.cos(ang), np.sin(ang)
    out = np.empty_like(p)
    out[:, 0] = ca * q[:, 0] + sa * q[:, 2]
    out[:, 1] = q[:, 1]
    out[:, 2] = -sa * q[:, 0] + ca * q[:, 2]
    return out + c


def skin_field(p: np.ndarray, *, carved: bool = True) -> np.ndarray:
    """Signed distance (mm, approximate) of the skin; ``carved=False`` leaves out the eye and mouth openings
    (used to colour the mouth interior)."""
    E, S, C = sdf.ellipsoid, sdf.smin, sdf.capsule
    d = E(p, (0, 20, -6), (77, 90, 97))                       # cranium
    d = S(d, E(p, (0, 28, 28), (66, 60, 66)), 22)             # forehead
    d = S(d, E(p, (0, -30, 40), (56, 60, 52)), 20)            # mid face
    d = S(d, E(p, (0, -78, 58), (38, 30, 40)), 18)            # maxilla / mouth mass
    d = S(d, E(p, (0, -96, 38), (42, 30, 48)), 20)            # mandible
    d = S(d, E(p, (0, -111, 80), (21, 16, 15)), 12)           # chin
    for s in (1, -1):
        d = S(d, C(p, (s * 18, -112, 66), (s * 45, -85, 6), 8), 22)    # jaw line
        d = S(d, C(p, (s * 45, -85, 6), (s * 55, -30, -2), 9), 22)      # ramus up to the ear
        d = S(d, E(p, (s * 38, -44, 64), (24, 28, 19)), 22)   # cheeks
        d = S(d, E(p, (s * 49, -10, 55), (14, 10, 14)), 9)    # cheekbones
        d = S(d, E(p, (s * 45, -30, 50), (16, 24, 17)), 14)   # buccal fill (no gaunt hollow)
        d = S(d, E(p, (s * 47, -64, 34), (11, 18, 20)), 16)   # masseter: cheek into jaw, no notch (no jowl)
        d = S(d, E(p, (s * 53, -44, 24), (9, 20, 15)), 14)    # side of the face: no hollow between ear and cheek
        d = S(d, C(p, (s * 6, 15, 86), (s * 44, 19, 70), 6.5), 7)   # brow ridge
        d = S(d, E(p, (s * 70, 4, -10), (7, 18, 20)), 8)      # temple/ear root
    # nose
    d = S(d, C(p, (0, 4, 88), (0, -33, 110.5), 5.0), 8)
    d = S(d, E(p, (0, -26, 98), (11, 18, 10)), 8)
    d = S(d, E(p, (0, -36, 101), (11.5, 8, 8)), 6)             # lower nose, between the alae
    d = S(d, sdf.sphere(p, (0, -36, 109.5), 8.5), 5)
    for s in (1, -1):
        d = S(d, E(p, (s * 10.0, -41, 98.5), (4.8, 4.8, 5.8)), 8)
    # lips
    d = S(d, E(p, (0, -74.8, 94.5), (24, 6.3, 6.0)), 8)
    d = S(d, E(p, (0, -89.5, 93.5), (21, 7.3, 6.5)), 8)
    # ears
    for s in (1, -1):
        # the pinna, turned out from the head at its back edge; a rim (helix), a bowl (concha), a lobe
        q = _rot_y(p, (s * 71.0, 0.0, -2.0), s * np.radians(22))
        ear = E(q, (s * 75.5, -3, -12), (4.2, 30, 17.5))
        ear = S(ear, E(q, (s * 75.0, -30, -9), (3.6, 7.5, 7.0)), 3.0)
        ear = sdf.subtract(ear, E(q, (s * 79.2, -5, -12.5), (2.6, 22, 12.0)), 1.2)
        ear = sdf.subtract(ear, E(q, (s * 77.0, -11, -6.5), (3.0, 8.0, 6.0)), 1.0)
        d = S(d, ear, 2.5)
        d = S(d, E(p, (s * 71.0, -9, -6), (4.0, 15, 8.0)), 4.0)
    # neck
    q = p - np.array([0.0, 0.0, -10.0])
    neck = (np.hypot(q[:, 0] / 51.0, q[:, 2] / 47.0) - 1.0) * 47.0
    neck = np.maximum(neck, p[:, 1] + 30.0)
    d = S(d, neck, 14)
    # lid masses around the sockets
    for s in (1, -1):
        d = S(d, sdf.sphere(p, eye_centre(s), R_LIDMASS), 4.0)
    if not carved:
        return d
    for s in (1, -1):
        d = sdf.subtract(d, sdf.sphere(p, eye_centre(s), R_CAVITY), 0.5)
        d = sdf.subtract(d, _almond(p, s), 0.9)
        d = sdf.subtract(d, E(p, (s * 6.5, -48.5, 105), (3.2, 2.2, 5.0)), 1.0)   # nostrils
    slit = sdf.round_box(p, (0, MOUTH_Y, LIP_Z), (MOUTH_HALF_W, MOUTH_GAP, 14), MOUTH_GAP)
    cavity = E(p, (0, -83, 72), (26, 18, 22))
    d = sdf.subtract(d, sdf.smin(slit, cavity, 3.0), 0.6)
    return d


@dataclass
class Mesh:
    """A triangle mesh: vertices (n, 3) float64 mm, faces (m, 3) int64, colours (n, 3) float64 in 0..1."""

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray | None = None


def skin_raw(h: float = 1.25) -> Mesh:
    """Contour the skin field (voxel ``h`` mm) and cut the neck with a plane."""
    v, f = sdf.contour(skin_field, (-86, -176, -112), (86, 124, 122), h)
    return Mesh(v, f)


# ----------------------------------------------------------------------------------------------------------
# Generated parts


def _grid_faces(nu: int, nv: int, *, wrap_u: bool = False, offset: int = 0, flip: bool = False) -> np.ndarray:
    """Triangles of an nu × nv vertex grid (index u*nv + v), optionally closed in u."""
    us = nu if wrap_u else nu - 1
    out = []
    for u in range(us):
        u1 = (u + 1) % nu
        for v in range(nv - 1):
            a, b, c, d = u * nv + v, u1 * nv + v, u1 * nv + v + 1, u * nv + v + 1
            out.append((a, b, c) if not flip else (a, c, b))
            out.append((a, c, d) if not flip else (a, d, c))
    return np.asarray(out, dtype=np.int64) + offset


def _sphere_dir(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Unit vectors for azimuth phi (about +y, 0 = forward, + towards +x) and elevation theta (radians)."""
    return np.stack([np.sin(phi) * np.cos(theta), np.sin(theta), np.cos(phi) * np.cos(theta)], axis=-1)


def lid_margin(phi: np.ndarray, upper: bool, r: float) -> np.ndarray:
    """Neutral elevation (radians) of a lid margin at azimuth phi (radians, measured towards the outer
    corner), for a margin at radius r: tangent to the iris at phi = 0, meeting the other lid at the corners."""
    theta0 = np.arcsin(R_IRIS / r)
    phic = np.arcsin(ALMOND_W / r)
    t = np.clip(1.0 - (phi / phic) ** 2, -1.5, 1.0)
    prof = np.sign(t) * np.abs(t) ** 0.75
    lift = 0.06 * ALMOND_W / r * np.clip(phi / phic, -1, 1)   # follow the almond's tilt at the corners
    return (theta0 * prof if upper else -theta0 * prof) + lift


@dataclass
class Lid:
    """A generated eyelid shell: mesh plus, per vertex, its (phi, theta, r) about the eye centre."""

    mesh: Mesh
    phi: np.ndarray
    theta: np.ndarray
    radius: np.ndarray
    margin_index: int     # vertex at phi = 0 on the margin row (FP 3.1 .. 3.4)
    upper: bool
    side: int


LID_ROWS = np.radians([0.0, 1.0, 2.5, 4.5, 7.0, 10.0, 14.0, 19.0, 25.0, 33.0, 42.0, 52.0, 63.0, 76.0])


def make_lid(side: int, upper: bool, n_phi: int = 41) -> Lid:
    """One eyelid shell (upper or lower, left side=+1 / right side=−1), in face coordinates.

    The shell has an outer and an inner sheet joined by a rounded margin; its columns run from the margin
    away from the eye opening.  phi spans the opening plus 25 degrees beyond each corner (hidden inside the
    socket)."""
    r_in, r_out = (R_LID_IN_UP, R_LID_OUT_UP) if upper else (R_LID_IN_LO, R_LID_OUT_LO)
    r_mid = 0.5 * (r_in + r_out)
    phic = np.arcsin(ALMOND_W / r_mid)
    phi = np.linspace(-phic - np.radians(25), phic + np.radians(25), n_phi)   # towards the outer corner
    m0 = lid_margin(phi, upper, r_mid)
    sgn = 1.0 if upper else -1.0
    # cross-section rows: outer sheet (far -> margin), margin round, inner sheet (margin -> far)
    rows: list[tuple[float, float]] = []        # (radius, angular offset away from the opening)
    for off in LID_ROWS[::-1]:
        rows.append((r_out, off + np.radians(0.9)))
    rows.append((r_mid + 0.3 * (r_out - r_mid), np.radians(0.25)))
    rows.append((r_mid, 0.0))
    rows.append((r_mid - 0.3 * (r_mid - r_in), np.radians(0.25)))
    for off in LID_ROWS:
        rows.append((r_in, off + np.radians(0.9)))
    nv = len(rows)
    th_l: list[float] = []
    r_l: list[float] = []
    ph_l: list[float] = []
    for j in range(n_phi):
        for r, off in rows:
            th_l.append(m0[j] + sgn * off)
            ph_l.append(phi[j])
            r_l.append(r)
    PH, TH, R = np.array(ph_l), np.array(th_l), np.array(r_l)
    c = eye_centre(side)
    dirs = _sphere_dir(PH * side, TH)
    V = c + dirs * R[:, None]
    F = _grid_faces(n_phi, nv, flip=(upper == (side > 0)))
    # close the two far edges and the two side edges are left open (inside the socket, never seen)
    margin_row = len(LID_ROWS) + 1
    mid = n_phi // 2
    cols = np.full((len(V), 3), SKIN)
    cols[np.abs(np.arange(len(V)) % nv - margin_row) <= 1] = LASH if upper else LIDRIM
    return Lid(Mesh(V, F, cols), PH, TH, R, mid * nv + margin_row, upper, side)


SKIN = np.array([0.86, 0.68, 0.56])
LIPS = np.array([0.72, 0.38, 0.37])
LASH = np.array([0.16, 0.11, 0.09])
LIDRIM = np.array([0.66, 0.46, 0.42])
BROW = np.array([0.30, 0.21, 0.15])
HAIR = np.array([0.23, 0.16, 0.11])
MOUTH = np.array([0.42, 0.14, 0.15])
TEETH = np.array([0.94, 0.92, 0.85])
GUM = np.array([0.80, 0.45, 0.45])
TONGUE = np.array([0.78, 0.40, 0.42])
SCLERA = np.array([0.96, 0.95, 0.93])
IRIS = np.array([0.30, 0.45, 0.62])
PUPIL = np.array([0.03, 0.03, 0.04])


def make_eyeball(side: int) -> tuple[Mesh, Mesh, Mesh]:
    """Sclera (sphere without its front cap), iris disc and pupil disc, in face coordinates."""
    c = eye_centre(side)
    cap = np.arcsin(R_IRIS / R_EYE)            # angle of the iris rim from the eye axis
    n_az, n_pol = 36, 18
    pol = np.linspace(cap, np.pi, n_pol)       # polar angle from +z
    az = np.linspace(0, 2 * np.pi, n_az, endpoint=False)
    A, Pp = np.meshgrid(az, pol, indexing="ij")
    d = np.stack([np.sin(Pp) * np.cos(A), np.sin(Pp) * np.sin(A), np.cos(Pp)], -1).reshape(-1, 3)
    Vs = c + R_EYE * d
    Fs = _grid_faces(n_az, n_pol, wrap_u=True, flip=True)
    Vs, Fs = _weld(Vs, Fs)              # one vertex at the back pole, no degenerate triangles
    # iris: rings from its rim to the pupil rim, flat at the rim plane
    z_iris = R_EYE * np.cos(cap)
    radii = np.linspace(R_IRIS, R_PUPIL, 6)
    ring = np.stack([np.cos(az), np.sin(az)], -1)
    Vi = np.concatenate([np.column_stack([ring * rr, np.full(n_az, z_iris + 0.15 * (R_IRIS - rr) / R_IRIS)])
                         for rr in radii]) + c
    Fi = _grid_faces(6, n_az, wrap_u=False).reshape(-1, 3)
    Fi = _ring_faces(len(radii), n_az)
    # pupil: a fan just in front of the iris's inner rim
    zp = z_iris + 0.17
    Vp = np.concatenate([[[0.0, 0.0, zp + 0.02]], np.column_stack([ring * R_PUPIL * 1.05, np.full(n_az, zp)])]) + c
    Fp = np.array([(0, 1 + k, 1 + (k + 1) % n_az) for k in range(n_az)], dtype=np.int64)
    # iris colour: a dark limbal ring, lighter towards the pupil
    ring_t = np.repeat(np.linspace(0.0, 1.0, len(radii)), n_az)
    Ci = (IRIS[None, :] * (0.55 + 0.45 * np.clip(ring_t * 3, 0, 1))[:, None]
          + (ring_t ** 2)[:, None] * np.array([0.12, 0.08, 0.0]))
    Ci = np.clip(Ci, 0, 1)
    return (Mesh(Vs, Fs, np.tile(SCLERA, (len(Vs), 1))), Mesh(Vi, Fi, Ci),
            Mesh(Vp, Fp, np.tile(PUPIL, (len(Vp), 1))))


def _ring_faces(n_rings: int, n_az: int) -> np.ndarray:
    out = []
    for r in range(n_rings - 1):
        for k in range(n_az):
            a, b = r * n_az + k, r * n_az + (k + 1) % n_az
            c_, d = (r + 1) * n_az + (k + 1) % n_az, (r + 1) * n_az + k
            out += [(a, b, c_), (a, c_, d)]
    return np.asarray(out, dtype=np.int64)


TEETH_FRONT_Z = 91.5
TEETH_LINE_Y = MOUTH_Y - 0.3


def make_teeth(upper: bool, n_u: int = 121) -> Mesh:
    """A curved slab of teeth with notches between teeth and a gum band, in face coordinates."""
    a, b, psimax = 21.0, 21.0, np.radians(100)
    psi = np.linspace(-psimax, psimax, n_u)
    x = a * np.sin(psi)
    z = TEETH_FRONT_Z - b * (1 - np.cos(psi))
    # outward normal of the arch in the x-z plane
    tx, tz = a * np.cos(psi), b * np.sin(psi)
    nrm = np.stack([tz, -tx], -1) * -1
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    nrm *= -1
    # tooth boundaries along |psi|, widths incisor..molar (front to back)
    widths = np.array([8.5, 6.5, 7.5, 7.0, 7.0, 10.0, 10.0]) if upper else np.array([5.5, 6.0, 7.0, 7.0, 7.0, 11.0, 11.0])
    arc = np.concatenate([[0], np.cumsum(np.hypot(np.diff(x), np.diff(z)))])
    s = np.abs(arc - arc[n_u // 2])
    bounds = np.cumsum(widths) * (s.max() / widths.sum())
    dist_b = np.min(np.abs(s[:, None] - np.concatenate([[0.0], bounds])[None, :]), axis=1)
    notch = np.exp(-(dist_b / 0.7) ** 2)
    notch[s < 0.5] *= 1.0
    thick = np.interp(s, [0, 8, 20, 40], [2.4, 3.5, 6.0, 8.0])
    height = 9.5 if upper else 8.5
    gum = 6.0
    sgn = 1.0 if upper else -1.0
    y_edge = TEETH_LINE_Y + sgn * (0.0 + 0.9 * notch)
    y_root = np.full(n_u, TEETH_LINE_Y + sgn * (height + gum))
    # cross-section (outer face from root to edge, edge, inner face back to root): parameters (t, h)
    sec = [(0.0, 1.0), (0.0, 0.62), (0.0, 0.3), (0.05, 0.06), (0.3, 0.0), (0.7, 0.0), (0.95, 0.06),
           (1.0, 0.3), (1.0, 0.62), (1.0, 1.0)]
    v_l: list[tuple[float, float, float]] = []
    c_l: list[Any] = []
    for i in range(n_u):
        for t, hh in sec:
            out = (0.25 * notch[i] if t < 0.5 else 0.0)
            off = -(t * thick[i]) - out
            y = y_edge[i] + (y_root[i] - y_edge[i]) * hh
            v_l.append((x[i] + nrm[i, 0] * off, y, z[i] + nrm[i, 1] * off))
            in_gum = abs(y - TEETH_LINE_Y) > height
            c_l.append(GUM if in_gum else TEETH * (1 - 0.25 * notch[i]))
    V = np.array(v_l)
    F = _grid_faces(n_u, len(sec), flip=not upper)
    # end caps
    ns = len(sec)
    caps = []
    for base, fl in ((0, True), ((n_u - 1) * ns, False)):
        for k in range(1, ns - 1):
            tri = (base, base + k, base + k + 1)
            caps.append(tri if fl != (not upper) else tri[::-1])
    F = np.concatenate([F, np.asarray(caps, dtype=np.int64)])
    C = np.array(c_l)
    a_ = V[F[:, 1]] - V[F[:, 0]]
    b_ = V[F[:, 2]] - V[F[:, 0]]
    F = F[np.linalg.norm(np.cross(a_, b_), axis=1) > 1e-9]      # drop zero-area cap triangles
    return Mesh(V, F, C)


def make_tongue(n_u: int = 24, n_v: int = 20) -> Mesh:
    """The tongue: a flattened, tapered blob lying on the mouth floor with its tip at the teeth line."""
    u = np.linspace(0, np.pi, n_v)               # polar from the tip (front) to the back
    w = np.linspace(0, 2 * np.pi, n_u, endpoint=False)
    U, W = np.meshgrid(u, w, indexing="ij")
    # local: z forward along the tongue, x across, y up
    zl = np.cos(U)
    rad = np.sin(U) * (0.55 + 0.45 * np.clip((1 - zl) / 1.2, 0, 1))
    xl = rad * np.cos(W)
    yl = rad * np.sin(W)
    half_len, half_w, half_h = 21.0, 17.0, 5.5
    top = yl > 0
    y = np.where(top, yl * half_h * 0.9, yl * half_h * 1.1)
    x = xl * half_w
    z = zl * half_len
    # groove along the middle of the top and the tip slightly raised
    y = y - 0.9 * np.exp(-(x / 4.0) ** 2) * top
    y = y + 1.5 * np.clip(zl, 0, 1) ** 3
    V = np.stack([x, y, z], -1).reshape(-1, 3) + np.array([0.0, -88.5, 69.0])
    tris: list[tuple[int, int, int]] = []
    for i in range(n_v - 1):
        for k in range(n_u):
            a, b = i * n_u + k, i * n_u + (k + 1) % n_u
            c_, d = (i + 1) * n_u + (k + 1) % n_u, (i + 1) * n_u + k
            tris += [(a, d, c_), (a, c_, b)]
    V, F = _weld(V, np.asarray(tris, dtype=np.int64))
    return Mesh(V, F, np.tile(TONGUE, (len(V), 1)))


def _weld(V: np.ndarray, F: np.ndarray, tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Merge coincident vertices (the poles of parametric grids), keeping first-occurrence order."""
    key = np.round(V / tol).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    remap = np.empty_like(order)
    remap[order] = np.arange(len(order))
    newV = V[first[order]]
    F2 = remap[inv.reshape(-1)][F]
    keep = (F2[:, 0] != F2[:, 1]) & (F2[:, 1] != F2[:, 2]) & (F2[:, 0] != F2[:, 2])
    return newV, F2[keep]
