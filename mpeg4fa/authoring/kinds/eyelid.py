"""``eyelid`` (FAPs 19-22): the generated lid shells slide on spheres about the eye centre."""

from __future__ import annotations

from typing import Any

import numpy as np

from ... import spec
from ..builder import Effect, EffectBuilder, MeshMotion
from ..paths import _rot_many


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    fap = r["fap"]
    upper = spec.fap(fap).positive_motion == "down"
    side = 1 if r["lead"] in ("3.1", "3.3") else -1
    lids = [li for li in eb.rig.lids if li.upper == upper and li.side == side]
    borders = eb._borders(r, fap)
    if not lids:
        return _fallback(eb, r, upper, side, borders)
    li = lids[0]
    irisd0 = eb.fapu["IRISD0"]
    # per vertex: the column's margin moves in y linearly with a, from its own neutral margin height
    # towards the other lid's neutral margin; a = IRISD0 brings the centre column's margin there.
    s_own = np.sin(li.own_margin)
    s_oth = np.sin(li.other_margin)
    span = np.maximum((s_own - s_oth) * (1.0 if upper else -1.0), 0.0)
    sign = -1.0 if upper else 1.0
    th0, ph, rad = li.theta, li.phi, li.radius
    c = li.centre
    P0 = eb.rig.skin.vertices[li.index]
    # the far part of the shell (tucked under the skin, up to over the top of the eyeball) follows the
    # margin less, so that it neither wraps over the pole nor folds when the lid opens wide
    # (the columns meet at the pole: no shift there; the fall-off spans the whole way from the margin)
    taper = np.clip(np.cos(th0) / np.maximum(np.cos(li.own_margin), 1e-6), 0.0, 1.0)

    def traj(a: float) -> np.ndarray:
        s = a / irisd0                       # 1 = the centre column reaches the other lid's margin
        target = np.clip(s_own + sign * s * span, -1.0, 1.0)
        th = th0 + (np.arcsin(target) - li.own_margin) * taper
        dirs = np.stack([np.sin(ph * li.side) * np.cos(th), np.sin(th), np.cos(ph * li.side) * np.cos(th)], -1)
        return c + dirs * rad[:, None] - P0

    return Effect(fap, [MeshMotion(eb.rig.skin.name, li.index, traj)], borders=borders)


def _fallback(eb: EffectBuilder, r: dict[str, Any], upper: bool, side: int, borders) -> Effect:
    """A mesh without lid shells: rotate a region around the lid point about the eye centre."""
    fap = r["fap"]
    lead = eb.rig.fp(r["lead"])
    pupil = eb.rig.fp("3.5" if side > 0 else "3.6")
    irisd0 = eb.fapu["IRISD0"]
    centre = pupil - np.array([0.0, 0.0, 1.0 * irisd0])
    rel = lead - centre
    rr = np.linalg.norm(rel)
    r2 = dict(r)
    r2.setdefault("radius", "0.9 IRISD0")
    w = eb._region_weight(r2, lead)
    idx = np.nonzero(w > 1e-3)[0]
    ww = w[idx]
    P0 = eb.g.V[idx]
    ax = np.array([1.0, 0.0, 0.0])
    # angle per unit a (model units of lid travel) along the arc
    rate = 1.0 / max(float(rr), 1e-6) * (1 if upper else -1)

    def traj(a: float) -> np.ndarray:
        return _rot_many(P0, centre, ax, ww * rate * a) - P0

    return Effect(fap, [MeshMotion(eb.rig.skin.name, idx, traj)], borders=borders)
