"""``pupil`` (FAPs 29/30): the pupil disc scales (D4)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..builder import Effect, EffectBuilder
from ._eye import eye_mesh_fallback, eye_side


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    fap = r["fap"]
    side = eye_side(r)
    group = "pupil_l" if side > 0 else "pupil_r"
    if not any(p.group == group for p in eb.rig.parts):
        return eye_mesh_fallback(eb, r, side, "pupil", np.zeros(3))
    part = next(p for p in eb.rig.parts if p.group == group)
    c = eb.rig.pupil_centres[side]
    diam = 2.0 * float(np.max(np.linalg.norm((part.vertices - c)[:, :2], axis=1)))
    # D4 scale: factor 1 + a (scaleDef - 1): the pupil diameter grows by a (model units)
    k = float(r.get("amplitude", 1.0)) / diam
    return Effect(fap, transforms=[(group, 2, np.array([1.0 + k, 1.0 + k, 1.0]))], borders=eb._borders(r, fap))
