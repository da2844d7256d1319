"""``tongue`` (FAPs 43-46): a region of the tongue translates (the skin without a tongue)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import weights as W
from ..builder import Effect, EffectBuilder, MeshMotion
from ..paths import _path
from . import skin


def tongue_part(eb: EffectBuilder) -> tuple[str, np.ndarray] | None:
    p = eb.rig.by_role("tongue")
    return (p.name, p.vertices) if p is not None else None


def _weight(eb: EffectBuilder, r: dict[str, Any], V: np.ndarray) -> np.ndarray:
    lead = eb.rig.fp(r["lead"])
    R = eb.L(r, "radius", "0.4 MW0")
    d = np.linalg.norm(V - lead, axis=1)
    return W.smoothstep(1.0 - d / R)


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    fap = r["fap"]
    t = tongue_part(eb)
    if t is None:
        return skin.build(eb, r)
    name, V = t
    w = _weight(eb, r, V)
    idx = np.nonzero(w > 1e-3)[0]
    ww = w[idx]
    path = _path(r, fap, eb.unit[fap])

    def traj(a: float) -> np.ndarray:
        return ww[:, None] * path(a)[None, :]

    return Effect(fap, [MeshMotion(name, idx, traj)], borders=eb._borders(r, fap))
