"""``jaw_rotate`` (open_jaw, FAP 3): the Jaw Transform turns about the joint, a skin table carries the chin."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..builder import Effect, EffectBuilder, MeshMotion
from ..jaw import interp_rows, jaw_clearance
from ..paths import _rot_many


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    fap = r["fap"]
    pivot, rate, tr = eb.jaw_rates()
    w = eb.jaw_weight(bool(r.get("lips_follow", False)))
    ax = np.array([1.0, 0.0, 0.0])
    if r.get("unfold", True):          # raise the fall-off where the opening would fold the skin
        g = eb.g
        disps = [_rot_many(g.V, pivot, ax, np.full(g.n, rate * a)) - g.V + tr[None, :] * a
                 for a in eb._check_amps(fap)]
        w = eb._envelope(w, disps, ~g.main, margin=2.0)
    borders = eb._borders(r, fap)
    g = eb.g

    def rigid(a: float, P: np.ndarray, wv: np.ndarray) -> np.ndarray:
        return _rot_many(P, pivot, ax, wv * rate * a) - P + (wv[:, None] * tr[None, :]) * a

    push = jaw_clearance(eb, w, rigid, borders, float(eb.L(r, "clearance", 2.5)))
    idx = np.nonzero((w > 1e-3) | (np.abs(push).max(axis=0) > 1e-6))[0]
    ww = w[idx]
    P0 = g.V[idx]
    bx = np.asarray(borders, np.float64) * eb.unit[fap]
    pz = push[:, idx]                                      # (N, K) forward push at the borders

    def traj(a: float, ww=ww, P0=P0, bx=bx, pz=pz) -> np.ndarray:
        out = rigid(a, P0, ww)
        out[:, 2] += interp_rows(a, bx, pz)
        return out

    e = Effect(fap, [MeshMotion(eb.rig.skin.name, idx, traj)], borders=borders)
    if any(p.group == "jaw" for p in eb.rig.parts):
        e.transforms.append(("jaw", 1, np.array([1.0, 0.0, 0.0, rate])))
        e.transforms.append(("jaw", 3, tr.copy()))
    return e
