"""``tongue_roll`` (FAP 47): the tongue's sides roll up about its long axis."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import weights as W
from ..builder import Effect, EffectBuilder, MeshMotion
from ..paths import _rot_many
from . import skin
from .tongue import tongue_part


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    """Sides roll up about the tongue's long axis (through 6.2, along z): concave upward (FAP 47)."""
    fap = r["fap"]
    t = tongue_part(eb)
    if t is None:
        r2 = dict(r, direction="up")
        return skin.build(eb, r2)
    name, V = t
    c = eb.rig.fp("6.2")
    half = 0.5 * abs(eb.rig.fp("6.3")[0] - eb.rig.fp("6.4")[0])
    x = V[:, 0] - c[0]
    w = W.smoothstep(np.abs(x) / max(half, 1e-6))
    idx = np.nonzero(w > 1e-3)[0]
    P0 = V[idx]
    sgn = np.sign(x[idx])
    ww = w[idx]
    ax = np.array([0.0, 0.0, 1.0])

    def traj(a: float) -> np.ndarray:
        return _rot_many(P0, c, ax, sgn * ww * a) - P0

    return Effect(fap, [MeshMotion(name, idx, traj)], borders=eb._borders(r, fap))
