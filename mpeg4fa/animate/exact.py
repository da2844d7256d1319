"""The exact FaceDefTables form of an :class:`Animation` evaluated independently of the baked points:
local = neutral + Σ_j weights[t, j] · deltas_j (scattered at indices_j; D3), then the Transform chain of each
mesh instance, rebuilt per frame from the TransformTrack fields (T·C·R·SR·S·SR⁻¹·C⁻¹, D4, D9)."""

from __future__ import annotations

import numpy as np

from ..errors import ValidationError
from ..model._geometry import compose, trs_affine


def exact_points(anim) -> list[np.ndarray]:
    """Per mesh, (T, N, 3) float64 Face-frame points computed from ``coords`` and ``transforms``."""
    t = anim.n_frames
    local = []
    for dc in anim.coords:
        pts = np.broadcast_to(dc.neutral.astype(np.float64), (t,) + dc.neutral.shape).copy()
        w = dc.weights if dc.weights is not None else np.zeros((t, 0))
        for j, tg in enumerate(dc.targets):
            pts[:, tg.indices] += w[:, j, None, None] * tg.deltas.astype(np.float64)[None]
        local.append(pts)
    affs: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def track_affine(k: int) -> tuple[np.ndarray, np.ndarray]:
        if k not in affs:
            tr = anim.transforms[k]
            own = trs_affine(tr.translation, tr.rotation, tr.scale, tr.center, tr.scale_orientation)
            affs[k] = own if tr.parent < 0 else compose(track_affine(tr.parent), own)
        return affs[k]

    out = []
    for m in anim.meshes:
        p = local[m.coord]
        if m.transform >= 0:
            lin, off = track_affine(m.transform)
            p = np.einsum("tij,tnj->tni", lin, p) + off[:, None, :]
        out.append(p)
    return out


def check_exact(anim, atol: float = 1e-4) -> float:
    """Largest |exact − baked| / max(1, |exact|) over all meshes (float32 points carry a relative rounding
    error); :class:`ValidationError` if it exceeds ``atol``."""
    worst = 0.0
    for m, p in zip(anim.meshes, exact_points(anim)):
        if p.shape != m.points.shape:
            raise ValidationError(f"mesh {m.name}: exact form has shape {p.shape}, points {m.points.shape}")
        if p.size:
            worst = max(worst, float(np.max(np.abs(p - m.points) / np.maximum(1.0, np.abs(p)))))
    if worst > atol:
        raise ValidationError(f"the exact form differs from the baked points by {worst:g} (> {atol:g})")
    return worst
