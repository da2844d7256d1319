"""Helpers of the eye kinds: the side of a recipe's eye, and the mesh fallback of a rig without eye parts."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import weights as W
from ..builder import Effect, EffectBuilder, MeshMotion
from ..paths import _rot_many


def eye_mesh_fallback(eb: EffectBuilder, r: dict[str, Any], side: int, motion: str, axis: np.ndarray) -> Effect:
    fap = r["fap"]
    pupil = eb.rig.fp("3.5" if side > 0 else "3.6")
    irisd0 = eb.fapu["IRISD0"]
    centre = pupil - np.array([0.0, 0.0, irisd0])
    d = np.linalg.norm(eb.g.V - pupil, axis=1)
    w = W.smoothstep(1.0 - d / (0.75 * irisd0)) * eb.g.main
    idx = np.nonzero(w > 1e-3)[0]
    ww = w[idx]
    P0 = eb.g.V[idx]

    if motion == "rotate":
        def traj(a: float) -> np.ndarray:
            return _rot_many(P0, centre, axis, ww * a) - P0
    elif motion == "translate":
        def traj(a: float) -> np.ndarray:
            return ww[:, None] * axis[None, :] * a
    else:   # pupil dilation: radial in x-y about the pupil centre
        rel = P0 - pupil
        rel[:, 2] = 0

        def traj(a: float) -> np.ndarray:
            return (ww * (d[idx] < irisd0 / 6 * 1.5))[:, None] * rel / (irisd0 / 3) * a

    return Effect(fap, [MeshMotion(eb.rig.skin.name, idx, traj)], borders=eb._borders(r, fap))


def eye_side(r: dict[str, Any]) -> int:
    """+1 for the left eye (lead 3.5), -1 for the right."""
    return 1 if r["lead"] == "3.5" else -1
