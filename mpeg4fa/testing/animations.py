"""A synthetic :class:`~mpeg4fa.animate.animation.Animation` for exporter tests and benchmarks.

It exercises what real faces have: a deformable grid "skin" Coordinate with morph targets of a FAP with
three intervals (D3 overlap weights of both signs, extrapolated past the outer borders), a viseme-style
target, a second instance of the same Coordinate under another Transform chain (a USE), a static
Coordinate with vertex colours and texture coordinates, and a rigid mesh without a deformable coord, under
a nested Transform chain with centers, a scaleOrientation, non-uniform and animated scale, animated
rotation and translation.

The baked points are computed here independently of the exporters' own matrix code: every VRML Transform
matrix is the explicit 4×4 product T·C·R·SR·S·SR⁻¹·C⁻¹ built with scipy's ``Rotation`` (D4, D9).
"""

from __future__ import annotations

import numpy as np

from ..animate.animation import AnimatedMesh, Animation, DeformedCoord, MorphTarget, TransformTrack


def overlap(p: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """D3 signed overlap length ℓ_j(P) of [0, P] with interval [lo, hi] (lo may be −inf, hi +inf)."""
    p = np.asarray(p, np.float64)
    pos = np.maximum(0.0, np.minimum(p, hi) - max(0.0, lo))
    neg = -np.maximum(0.0, min(0.0, hi) - np.maximum(p, lo))
    return np.where(p >= 0, pos, neg)


def _grid(nx: int, ny: int, size: float) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.meshgrid(np.linspace(-size, size, nx), np.linspace(-size, size, ny))
    z = 0.3 * size * np.cos(x / size) * np.cos(y / size)
    v = np.stack([x.ravel(), y.ravel(), z.ravel()], 1).astype(np.float32)
    i = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int32)
    return v, f


def _matrix(t, c, rot_xyzw, so_axis_angle, s) -> np.ndarray:
    """Explicit VRML97 product T·C·R·SR·S·SR⁻¹·C⁻¹ (4×4, column vectors)."""
    from scipy.spatial.transform import Rotation

    def tr(v):
        m = np.eye(4)
        m[:3, 3] = v
        return m

    def lin(a):
        m = np.eye(4)
        m[:3, :3] = a
        return m

    axis = np.asarray(so_axis_angle[:3], np.float64)
    n = np.linalg.norm(axis)
    sr = Rotation.from_rotvec(axis / n * so_axis_angle[3]).as_matrix() if n > 0 else np.eye(3)
    r = Rotation.from_quat(rot_xyzw).as_matrix()
    return (tr(t) @ tr(c) @ lin(r) @ lin(sr) @ lin(np.diag(s)) @ lin(sr.T) @ tr(-np.asarray(c)))


def synthetic_animation(n_frames: int = 12, nx: int = 6, ny: int = 5, fps: float = 25.0,
                        first_frame: int = 3, size: float = 10.0) -> Animation:
    """An Animation of ``n_frames`` frames (stream frames ``first_frame``, +1, +3, +4, …: one gap) with a
    skin grid of ``nx × ny`` points.  Model size ≈ 3·size model units."""
    from scipy.spatial.transform import Rotation

    frames = np.arange(n_frames, dtype=np.int64) + first_frame
    frames[n_frames // 2:] += 1                                 # a gap: numbering follows the stream
    times = frames / fps
    u = np.linspace(0.0, 1.0, n_frames)
    skin, skin_f = _grid(nx, ny, size)
    n = len(skin)
    rng = np.random.default_rng(7)
    lower = np.flatnonzero(skin[:, 1] < 0)
    mid = np.flatnonzero(np.abs(skin[:, 0]) < size * 0.5)

    # FAP 4 lower_t_midlip, borders [-100 0 50 200], extrapolate: P sweeps -150 .. 300 (both signs, beyond).
    p4 = np.interp(u, [0.0, 0.2, 0.6, 1.0], [0.0, -150.0, 300.0, 20.0])
    borders = [(-np.inf, 0.0), (0.0, 50.0), (50.0, np.inf)]
    s4 = 0.029296875                                            # MNS of the D1 model
    targets: list[MorphTarget] = []
    weights = []
    for j, (lo, hi) in enumerate(borders):
        d = (rng.normal(size=(len(mid), 3)) * [0.002, 0.01, 0.003]).astype(np.float32)
        targets.append(MorphTarget(f"fap04_lower_t_midlip_m0_i{j}", 4, 0, j, lo, hi, mid.astype(np.int64),
                                   (s4 * d).astype(np.float32)))
        weights.append(overlap(p4, lo, hi))
    # FAP 3 open_jaw, one interval [0 1000].
    p3 = 600.0 * np.sin(2 * np.pi * u) ** 2
    targets.append(MorphTarget("fap03_open_jaw_m0_i0", 3, 0, 0, 0.0, 1000.0, lower.astype(np.int64),
                               np.tile(np.array([0, -0.001 * s4 * 30, 0.0002], np.float32), (len(lower), 1))))
    weights.append(overlap(p3, 0.0, 1000.0))
    # Viseme 1 (PP) blend b in 0..63 on a few vertices, never used target (viseme 10) stays zero.
    b = 63.0 * u
    few = np.arange(0, n, 3, dtype=np.int64)
    targets.append(MorphTarget("viseme01_PP_m0_i0", 1, 1, 0, 0.0, 63.0, few,
                               (rng.normal(size=(len(few), 3)) * 0.004).astype(np.float32)))
    weights.append(overlap(b, 0.0, 63.0))
    targets.append(MorphTarget("viseme10_aa_m0_i0", 1, 10, 0, 0.0, 63.0, few[:4],
                               np.full((4, 3), 0.01, np.float32)))
    weights.append(np.zeros(n_frames))
    skin_coord = DeformedCoord(skin, targets, np.stack(weights, 1))

    eye, eye_f = _grid(3, 3, 1.0)
    eye = eye + np.array([3.0, 4.0, 3.0], np.float32)
    eye_coord = DeformedCoord(eye, [], np.zeros((n_frames, 0)))

    # Transforms: Head (parent -1) and Jaw (child of Head).
    yaw = Rotation.from_rotvec(np.outer(0.4 * np.sin(2 * np.pi * u), [0, 1, 0])).as_quat()
    head = TransformTrack("Head", -1, np.array([0, -10, 0], np.float64), np.array([0, 0, 1, 0.3], np.float64),
                          np.tile([0.0, 1.0, 0.5], (n_frames, 1)), yaw, np.tile([1.1, 0.9, 1.0], (n_frames, 1)),
                          True)
    pitch = Rotation.from_rotvec(np.outer(0.3 * u, [1, 0.2, 0])).as_quat()
    jaw = TransformTrack("Jaw", 0, np.array([0, -5, 2], np.float64), np.array([1, 1, 0, 0.7], np.float64),
                         np.stack([0 * u, -0.5 * u, 0.2 * u], 1) + [0, 0.2, 0], pitch,
                         np.stack([1 + 0.1 * u, 1 - 0.05 * u, 1 + 0 * u], 1), True)
    transforms = [head, jaw]

    def chain(k: int, t: int) -> np.ndarray:
        m = np.eye(4)
        while k >= 0:
            tr = transforms[k]
            m = _matrix(tr.translation[t], tr.center, tr.rotation[t], tr.scale_orientation, tr.scale[t]) @ m
            k = tr.parent
        return m

    def local(coord: DeformedCoord, t: int) -> np.ndarray:
        p = coord.neutral.astype(np.float64).copy()
        assert coord.weights is not None   # this fixture's coords have weights
        for j, tg in enumerate(coord.targets):
            p[tg.indices] += coord.weights[t, j] * tg.deltas.astype(np.float64)
        return p

    def baked(coord_pts, k: int) -> np.ndarray:
        out = np.empty((n_frames, len(coord_pts[0]), 3), np.float32)
        for t in range(n_frames):
            m = chain(k, t)
            out[t] = coord_pts[t] @ m[:3, :3].T + m[:3, 3]
        return out

    skin_local = [local(skin_coord, t) for t in range(n_frames)]
    eye_local = [eye.astype(np.float64)] * n_frames
    teeth, teeth_f = _grid(4, 2, 2.0)
    teeth = teeth + np.array([0, -6, 4], np.float32)
    meshes = [
        AnimatedMesh("Skin", skin_f, baked(skin_local, 1), coord=0, transform=1, color=np.array([0.9, 0.7, 0.6], np.float64)),
        AnimatedMesh("Skin copy", skin_f, baked(skin_local, 0), coord=0, transform=0,
                     color=np.array([0.5, 0.5, 0.9], np.float64)),
        AnimatedMesh("Eye", eye_f, baked(eye_local, 0), coord=1, transform=0, color=None,
                     vertex_colors=np.linspace(0, 1, len(eye) * 3, dtype=np.float32).reshape(-1, 3),
                     texcoords=(eye[:, :2] - eye[:, :2].min(0)).astype(np.float32) / 2.0),
        AnimatedMesh("Teeth", teeth_f, baked([teeth.astype(np.float64)] * n_frames, 1), coord=-1, transform=1,
                     color=np.array([1.0, 1.0, 0.95], np.float64)),
    ]
    return Animation(frames, times, fps, meshes, [skin_coord, eye_coord], transforms,
                     meta={"model": "synthetic", "stream": "synthetic"})


def large_animation(n_frames: int = 10_000, n_vertices: int = 10_000, n_targets: int = 120,
                    fps: float = 25.0) -> Animation:
    """A benchmark-sized Animation: one ``n_vertices`` skin with ``n_targets`` sparse morph targets (each
    ~3% of the vertices), no Transforms; baked points computed from the exact form."""
    side = int(np.ceil(np.sqrt(n_vertices)))
    v, f = _grid(side, side, 10.0)
    rng = np.random.default_rng(1)
    targets, weights = [], []
    u = np.arange(n_frames) / fps
    k = max(1, v.shape[0] // 32)
    for j in range(n_targets):
        idx = np.sort(rng.choice(v.shape[0], k, replace=False)).astype(np.int64)
        targets.append(MorphTarget(f"fap{3 + j % 66:02d}_t{j}_m0_i{j % 3}", 3 + j % 66, 0, j % 3, 0.0, 100.0, idx,
                                   (rng.normal(size=(k, 3)) * 1e-3).astype(np.float32)))
        weights.append(overlap(100 * np.sin(u * (0.5 + j / 40)) ** 2, 0.0, 100.0))
    w = np.stack(weights, 1)
    coord = DeformedCoord(v, targets, w)
    basis = np.zeros((n_targets, v.shape[0], 3), np.float32)
    for j, tg in enumerate(targets):
        basis[j, tg.indices] = tg.deltas
    pts = (w.astype(np.float32) @ basis.reshape(n_targets, -1)).reshape(n_frames, -1, 3)
    pts += v[None]
    frames = np.arange(n_frames, dtype=np.int64)
    return Animation(frames, frames / fps, fps, [AnimatedMesh("Skin", f, pts, coord=0, transform=-1)], [coord], [],
                     meta={"model": "synthetic-large"})
