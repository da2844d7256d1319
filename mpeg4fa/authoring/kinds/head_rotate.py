"""``head_rotate`` (FAPs 48-50): the Head Transform turns about 7.1, the neck counter-rotates."""

from __future__ import annotations

from typing import Any

import numpy as np

from ... import spec
from .. import weights as W
from ..builder import Effect, EffectBuilder, MeshMotion
from ..paths import _rot_many


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    """The Head Transform turns about 7.1; with ``neck`` set, a mesh table turns the lower neck back by
    the opposite angle (weight 0 at 7.1, 1 at the neck's cut), so the neck base stays in place."""
    fap = r["fap"]
    motion = spec.fap(fap).positive_motion
    axis = np.array({"down": (1.0, 0.0, 0.0), "left": (0.0, 1.0, 0.0), "right": (0.0, 0.0, 1.0)}[motion])
    e = Effect(fap, transforms=[("head", 1, np.array([*axis, 1.0]))], borders=eb._borders(r, fap))
    if r.get("neck", False):
        g = eb.g
        c = eb.rig.fp("7.1")
        # below a plane from under the chin (2.1) back to the nape (level with 7.1, behind it)
        es = eb.fapu["ES0"]
        chin = eb.rig.fp("2.1")
        p0 = np.array([0.0, chin[1] - 0.08 * es, chin[2]])
        p1 = np.array([0.0, c[1] - 0.15 * es, c[2] - 0.8 * es])
        dv = p1 - p0
        n = np.array([0.0, dv[2], -dv[1]])
        n /= np.linalg.norm(n)
        if n[1] < 0:
            n = -n
        below = -(g.V - p0) @ n
        w = W.smoothstep(below / eb.L(r, "neck_fade", "0.9 ES0")) * g.main
        if r.get("unfold", True):      # no fold where the twist concentrates (the head above stays rigid)
            disps = [_rot_many(g.V, c, axis, np.full(g.n, -a)) - g.V for a in eb._check_amps(fap)]
            w = eb._envelope(w, disps, ~g.main | (below <= 0))
        idx = np.nonzero(w > 1e-3)[0]
        ww = w[idx]
        P0 = g.V[idx]

        def traj(a: float) -> np.ndarray:
            return _rot_many(P0, c, axis, -ww * a) - P0

        e.meshes.append(MeshMotion(eb.rig.skin.name, idx, traj))
    return e
