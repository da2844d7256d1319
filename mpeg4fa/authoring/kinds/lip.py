"""``lip``: inner/outer lip contour profiles; ``shared = true`` groups (``lipshare``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import weights as W
from ..builder import Effect, EffectBuilder
from ..lipshare import corner_shared, lip_shared


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    """Lip FAPs: the lip band between the inner and outer contour carries a vertical profile (inner FAPs
    move the lip edge, outer FAPs the vermilion border, so equal values move the whole lip), a hat
    partition along x, and a biharmonic fall-off outside the lip.  ``shared = true``: one weight per lip
    (side upper/lower) or per mouth corner (side any), shared out among its FAPs (``lipshare``)."""
    g = eb.g
    fap = r["fap"]
    lead_lab = r["lead"]
    lead = eb.rig.fp(lead_lab)
    contour = r.get("contour", "inner")
    side = r["side"]
    R = eb.L(r, "radius", "0.4 MW0")
    core = eb.L(r, "core", "0.04 MW0")
    d = np.linalg.norm(g.V - lead, axis=1)
    active = g.main & (d < R)
    up_in = g.contour_y(["2.4", "2.6", "2.2", "2.7", "2.5"])
    up_out = g.contour_y(["8.3", "8.5", "8.1", "8.6", "8.4"])
    lo_in = g.contour_y(["2.4", "2.8", "2.3", "2.9", "2.5"])
    lo_out = g.contour_y(["8.3", "8.7", "8.2", "8.8", "8.4"])
    x, y = g.V[:, 0], g.V[:, 1]
    xc = max(abs(eb.rig.fp("8.3")[0]), abs(eb.rig.fp("8.4")[0]))
    lipvol = g.V[:, 2] > g.mid[2] - eb.L(r, "lip_depth", "0.2 MW0")
    inlips = lipvol & (np.abs(x) < xc)
    t_up = (y - up_in(x)) / np.maximum(up_out(x) - up_in(x), 1e-6)
    t_lo = (y - lo_in(x)) / np.minimum(lo_out(x) - lo_in(x), -1e-6)
    upper = g.side_val > 0
    t = np.where(upper, t_up, t_lo)
    t = np.clip(t, 0.0, None)
    band = inlips & (t <= 1)
    if r.get("shared", False) and side == "any":
        return corner_shared(eb, r)
    if r.get("shared", False) and side in ("upper", "lower"):
        return lip_shared(eb, r, band, inlips, {"upper": t_up, "lower": t_lo},
                      {"upper": (up_in, up_out), "lower": (lo_in, lo_out)})
    if contour == "inner":
        prof = 1.0 - W.smoothstep(t)
    else:
        prof = W.smoothstep(t)
    fixed = []
    vals = []
    same = (g.side_val > 0) if side == "upper" else (g.side_val < 0) if side == "lower" else np.ones(g.n, bool)
    corec = np.nonzero(active & (d <= core) & same)[0]
    fixed.append(corec)                          # the core first: it wins over the band profile
    vals.append(np.ones(len(corec)))
    sel = active & band & same
    if side == "any":                            # at the corners the two contours meet: no profile there
        sel &= np.abs(x - g.mid[0]) < abs(lead[0] - g.mid[0]) - 0.1 * eb.fapu["MW0"]
    fixed.append(np.nonzero(sel)[0])
    vals.append(prof[sel])
    zero = active & (d > 0.85 * R)
    if side == "upper":
        zero |= active & ~upper
    elif side == "lower":
        zero |= active & upper
    if contour == "inner":
        zero |= active & inlips & (t > 1.15)
        # deep inside the mouth the inner lip FAPs fade out
        zero |= active & g.interior & (g.V[:, 2] < g.mid[2] - eb.L(r, "depth", "0.3 MW0"))
    elif side != "any":
        zero |= active & g.interior & ~inlips
    else:
        zero |= active & g.interior & (g.V[:, 2] < g.mid[2] - eb.L(r, "depth", "0.45 MW0"))
    zero |= active & g.eye_zone
    fcore = eb.L(r, "fixed_core", "0.03 MW0")
    for lab in r.get("fixed", []):
        zero |= active & (g.dist(lab) <= fcore)
    zero &= ~np.isin(np.arange(g.n), fixed[0])
    zero &= ~np.isin(np.arange(g.n), np.concatenate(fixed))
    zi = np.nonzero(zero)[0]
    fi = np.concatenate(fixed + [zi])
    fv = np.concatenate(vals + [np.zeros(len(zi))])
    w = W.harmonic(g.V, g.F, fi, fv, k=int(r.get("k", 2)), active=active)
    hat = g.hat(list(r["hat"]), lead_lab) if "hat" in r else None
    return eb._mesh_translate(r, w, fap, hat=hat)
