"""``band``: a feature line (an eyebrow) moves as a band."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import weights as W
from ..builder import Effect, EffectBuilder


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    """A feature line (e.g. an eyebrow, through the ``curve`` points) that moves as a band: weight 1 on the
    line, biharmonic fall-off to 0 at ``above``/``below`` from it and at the eye sockets, times the hat
    partition along x (so that neighbouring FAPs with equal values move the band evenly)."""
    g = eb.g
    fap = r["fap"]
    curve = list(r["curve"])
    pts = np.array([eb.rig.fp(lab) for lab in curve])
    order = np.argsort(pts[:, 0])
    xs, ys = pts[order, 0], pts[order, 1]
    x = g.V[:, 0]
    side = np.sign(np.mean(xs)) if abs(np.mean(xs)) > 1e-9 else 0.0
    dy = g.V[:, 1] - np.interp(x, xs, ys)
    above = eb.L(r, "above", "0.95 ES0")
    below = eb.L(r, "below", "0.35 ES0")
    width = eb.L(r, "width", "0.05 ES0")
    reach = eb.L(r, "reach", "0.25 ES0")
    if side == 0:
        lo_x, hi_x = xs[0] - reach, xs[-1] + reach
    else:       # one side of the face: the band runs across the mid-line to the mirrored inner end
        inner = float(np.min(np.abs(xs)))
        outer = float(np.max(np.abs(xs))) + reach
        lo_x, hi_x = (-inner, outer) if side > 0 else (-outer, inner)
    inx = (x >= lo_x) & (x <= hi_x)
    front = g.normals[:, 2] > -0.1
    active = g.main & inx & (dy < above) & (dy > -below) & front
    one = active & (np.abs(dy) < width)
    zero = active & ((dy > 0.85 * above) | (dy < -0.85 * below) | g.eye_zone)
    rim = None
    if "rim_hold" in r:     # the rim of the eye opening stays too: the lid skin above it takes the stretch
        from scipy.spatial import cKDTree

        ez = np.nonzero(g.main & g.eye_zone)[0]
        if len(ez):
            dist, _ = cKDTree(g.V[ez]).query(g.V[active])
            rim = np.zeros(g.n, bool)
            rim[np.nonzero(active)[0]] = dist < eb.L(r, "rim_hold", 0.0)
            zero |= rim
    if rim is not None:     # ... and the full-weight band starts at the brow line: the lid skin below it is
        one &= dy > -0.2 * width     # all of the strip that a lowered brow compresses towards the held rim
    one &= ~zero
    fi = np.concatenate([np.nonzero(one)[0], np.nonzero(zero)[0]])
    fv = np.concatenate([np.ones(int(one.sum())), np.zeros(int(zero.sum()))])
    w = W.smoothstep(W.harmonic(g.V, g.F, fi, fv, k=int(r.get("k", 2)), active=active))
    # soft lateral (outer) ends of the band
    if side == 0:
        lat = np.minimum(x - lo_x, hi_x - x)
    else:
        lat = (hi_x - x) if side > 0 else (x - lo_x)
    w = w * W.smoothstep(lat / max(reach, 1e-6))
    if side != 0:       # ... and a soft inner end past the mid-line (no shear crease where the band stops)
        lat_in = (x - lo_x) if side > 0 else (hi_x - x)
        w = w * W.smoothstep(lat_in / max(hi_x - lo_x - reach, 1e-6) * 2.0)
    if "hat" in r:      # (brows: the envelope widens the band with its hat; fold-free that way)
        w *= g.hat(list(r["hat"]), r["lead"], min_sigma=eb.L(r, "hat_sigma", 0.0))
    fade = None
    if "fade_above" in r:   # fades upward (in y alone, from the line's highest point) after the widening:
        fa = eb.L(r, "fade_above", 0.0)            # a shear across a sideways motion, no fold
        fade = W.smoothstep((float(np.max(ys)) + fa - g.V[:, 1]) / max(fa, 1e-6))
    return eb._mesh_translate(r, w, fap, hold=rim, fade=fade)     # (a lowered brow never drags the rim down)
