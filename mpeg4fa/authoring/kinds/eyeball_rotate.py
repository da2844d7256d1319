"""``eyeball_rotate`` (FAPs 23-26): the eye Transform turns (D4)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ... import spec
from ..builder import Effect, EffectBuilder
from ._eye import eye_mesh_fallback, eye_side


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    fap = r["fap"]
    side = eye_side(r)
    axis = np.array([0.0, 1.0, 0.0]) if spec.fap(fap).positive_motion == "left" else np.array([1.0, 0.0, 0.0])
    group = "eye_l" if side > 0 else "eye_r"
    if not any(p.group == group for p in eb.rig.parts):
        return eye_mesh_fallback(eb, r, side, "rotate", axis)
    return Effect(fap, transforms=[(group, 1, np.array([*axis, 1.0]))], borders=eb._borders(r, fap))
