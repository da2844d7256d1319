"""Shared lip weights: one fold-free weight per lip (or per mouth corner), shared out among its FAPs.

Used by :class:`~mpeg4fa.authoring.builder.EffectBuilder` for recipes with ``shared = true`` (the ``lip`` kind, ``kinds/lip.py``):

* ``side = "upper"/"lower"`` (:func:`lip_shared`): the mid-lip FAPs 4, 5, 8–11, 51, 52, 55–58;
* ``side = "any"`` (:func:`corner_shared`): the lip-corner FAPs 6, 7, 12, 13, 53, 54, 59, 60.

A group has one weight U (n,) on the skin; ``EffectBuilder._mesh_translate`` widens it once per amplitude
and motion into its fold-free envelope U_a, and FAP k's shape at amplitude a (model units, D3) is
``U_a · share_k(a)``, with the shares of a group summing to 1 at every amplitude: equal values move the lip
(corner) once, one FAP alone a smooth patch that widens with the value and turns no triangle over.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from . import weights as W
from .builder import UNFOLD_MARGIN, Effect, EffectBuilder, MeshMotion
from .paths import _path

#: shared lip groups: the hats along the lip contour are at least this many times |D| wide (Gaussian width)
LIP_HAT_WIDEN = 0.5
#: a pressed lip pushes the other lip over at least this Gaussian width (× MW0) along x
PUSH_SIGMA = 0.3


def _split(t: np.ndarray, dn: float, height: np.ndarray | float, margin: float) -> np.ndarray:
    """Inner share p_in (n,) across a lip or corner: t = 0 on the inner, 1 on the outer contour (point);
    p_in = 1 − smoothstep((t − ½)/s + ½) with s = max(1, margin · 2|D| / height), so its slope stays
    fold-free at the displacement |D| = ``dn`` (model units) over a lip of that height (model units)."""
    s = np.maximum(1.0, margin * 2.0 * dn / height)
    return 1.0 - W.smoothstep(np.clip((t - 0.5) / s + 0.5, 0.0, 1.0))


def _lip_weight(eb: EffectBuilder, r: dict[str, Any], side: str, band: np.ndarray, inlips: np.ndarray
                ) -> np.ndarray:
    """The group weight (n,) of one lip (``side``): 1 on its band, biharmonic fall-off to 0 at
    ``group_radius`` (of recipe ``r``) from the mouth centre, on the other lip, at the eye sockets and deep in
    the mouth."""
    g = eb.g
    Rg = eb.L(r, "group_radius", "0.95 MW0")
    # per side and radius: the lower lip's own FAPs reach over the chin (group_radius 1.25 MW0), the weight a
    # pressing upper lip pushes it with keeps the pressing recipe's radius
    key = ("lipw", side, round(Rg, 9))
    if key not in eb._group_env:
        dm = np.linalg.norm(g.V - g.mid, axis=1)
        active = g.main & (dm < Rg)
        same = (g.side_val > 0) if side == "upper" else (g.side_val < 0)
        sel = active & band & same
        zero = active & ((dm > 0.85 * Rg) | ~same | g.eye_zone)
        zero |= active & g.interior & ~inlips & (g.V[:, 2] < g.mid[2] - eb.L(r, "depth", "0.3 MW0"))
        zero &= ~sel
        fi = np.concatenate([np.nonzero(sel)[0], np.nonzero(zero)[0]])
        fv = np.concatenate([np.ones(int(sel.sum())), np.zeros(int(zero.sum()))])
        eb._group_env[key] = W.harmonic(g.V, g.F, fi, fv, k=int(r.get("k", 2)), active=active)
    return eb._group_env[key]


def lip_shared(eb: EffectBuilder, r: dict[str, Any], band: np.ndarray, inlips: np.ndarray,
               ts: dict[str, np.ndarray], contours: dict[str, tuple[Callable, Callable]]) -> Effect:
    """A lip FAP of a shared group (``shared = true``; the group = one lip, ``side``, both contours).

    The group weight (n,) is the same for every FAP of the lip (:func:`_lip_weight`); the fold-free
    envelope widens it once per amplitude (``_mesh_translate``, ``group``).  Each FAP gets its share: the hat
    along x times the contour share across the lip (:func:`_split`; ``ts[side]`` (n,): 0 at the inner, 1 at
    the outer contour).  s = 1 up to the amplitude where that slope stays fold-free (the lead points move
    exactly 1 FAPU per unit); beyond, the share is fold-free too and the shares still sum to the group
    weight: equal values move the lip once, one FAP a smooth patch.

    ``press_from`` (FAP units, positive values = towards the other lip): from there on the lip pushes the
    other lip ahead of it (:func:`_press`), so a lip pressed into the other compresses both instead of
    crossing it (D2: an interval border there, the tables stay piecewise linear)."""
    g = eb.g
    fap = r["fap"]
    side = r["side"]
    contour = r.get("contour", "inner")
    t = ts[side]
    w = _lip_weight(eb, r, side, band, inlips)
    hat = g.hat(list(r["hat"]), r["lead"]) if "hat" in r else np.ones(g.n)
    c_in, c_out = contours[side]
    xcl = g.V[:, 0]
    height = np.maximum(np.abs(c_out(xcl) - c_in(xcl)), 1e-6)
    path = _path(r, fap, eb.unit[fap])

    def split(a: float, tt: np.ndarray, h: np.ndarray | float) -> np.ndarray:
        p_in = _split(tt, float(np.linalg.norm(path(a))), h, UNFOLD_MARGIN)
        return p_in if contour == "inner" else 1.0 - p_in

    def hat_at(a: float) -> np.ndarray:
        # along x the hats widen too (a round patch, no tent): still a partition of unity
        dn = float(np.linalg.norm(path(a)))
        return g.hat(list(r["hat"]), r["lead"], min_sigma=LIP_HAT_WIDEN * dn) if "hat" in r else hat

    def share(a: float) -> np.ndarray:
        return hat_at(a) * split(a, t, height)

    e = eb._mesh_translate(r, w, fap, hat=share(0.0), share=share, group=side)
    if "press_from" in r:
        other = "lower" if side == "upper" else "upper"
        lead_v = eb.rig.fp_vertex.get(r["lead"])
        s0 = share(0.0)
        scale = 1.0 / s0[lead_v[1]] if lead_v is not None and s0[lead_v[1]] > 0.05 else 1.0

        x_lead = eb.rig.fp(r["lead"])[0]
        i_lead = int(np.argmin(np.abs(xcl - x_lead) + 1e3 * ~g.main))

        def edge(a: float) -> np.ndarray:
            """(n,) how far the other lip is pushed, per unit of press depth, by x: at least this FAP's share
            of the motion at the pressing lip's inner edge, spread into a broad bump (no dents in the pushed
            lip and chin where the edge's hat narrows)."""
            e_ = np.minimum(scale * hat_at(a) * split(a, np.zeros(g.n), height), 1.0)
            sig = max(LIP_HAT_WIDEN * float(np.linalg.norm(path(a))), PUSH_SIGMA * eb.fapu["MW0"])
            bump = float(np.max(e_[np.abs(xcl - x_lead) < 0.05 * eb.fapu["MW0"]], initial=e_[i_lead]))
            return np.maximum(e_, bump * np.exp(-((xcl - x_lead) / sig) ** 2))

        _press(eb, r, e, other, _lip_weight(eb, r, other, band, inlips), edge, path)
    return e


def _press(eb: EffectBuilder, r: dict[str, Any], e: Effect, other: str, w_other: np.ndarray,
           edge: Callable[[float], np.ndarray], path: Callable[[float], np.ndarray]) -> None:
    """Add to ``e`` the push on the ``other`` lip (group weight ``w_other`` (n,)): at FAP value P > ``press_from`` = P_c (amplitude a, model units)
    the other lip moves along the vertical part of the press by ``edge(a)(x) · (|D(a)| − |D(a_c)|)`` on its
    band (``w_other`` widened into its fold-free envelope for that motion), so the inner-lip gap stops closing
    at contact: the gap at x changes by −edge · |D(a_c)| at most (D = ``path``; the pushed motion is sampled at
    the pressing FAP's own interval borders, D2)."""
    g = eb.g
    fap = r["fap"]
    unit = eb.unit[fap]
    ac = float(r["press_from"]) * unit
    cap = max((c for c in eb._check_amps(fap) if c > 0), default=0.0)
    vdir = np.array([0.0, float(np.sign(path(1.0)[1])), 0.0])
    frozen = ~g.main | g.eye_zone
    borders = e.borders
    m0 = e.meshes[0]
    shapes = []
    for bd in borders:
        a = bd * unit
        depth = max(0.0, float(np.linalg.norm(path(a)) - np.linalg.norm(path(ac)))) if a > ac else 0.0
        if depth == 0.0:
            shapes.append(np.zeros(g.n))
            continue
        de = min(depth, max(float(np.linalg.norm(path(cap)) - np.linalg.norm(path(ac))), 0.0) or depth)
        key = ("press", other, round(de, 9), vdir[1])
        if key not in eb._group_env:
            eb._group_env[key] = eb._unfold(w_other, lambda x: vdir * x, [de * 1.0])
        push = eb._group_env[key] * edge(a) * depth
        # both lips together (the press and the push are both vertical): the last flips where they meet
        # (at the corners) are removed on the sum, raised just enough along the motion
        dn = float(np.linalg.norm(path(a)))
        own = np.zeros(g.n)
        own[m0.index] = m0.traj(a) @ vdir
        tot = eb._envelope((own + push) / dn, [np.broadcast_to(vdir * dn, (g.n, 3))], frozen, margin=1.02)
        shapes.append(np.maximum(tot * dn - own, push))
    S = np.stack(shapes)                                         # (N, n) pushed distance at the borders
    sel = np.nonzero(S.max(axis=0) > 1e-4)[0]
    if len(sel) == 0:
        return
    bx = np.asarray(borders, np.float64) * unit
    Sp = S[:, sel]
    idx = np.union1d(m0.index, sel)
    pos_own = np.searchsorted(idx, m0.index)
    pos_push = np.searchsorted(idx, sel)
    own_traj = m0.traj

    def traj(a: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(bx, a) - 1, 0, len(bx) - 2))
        tt = (a - bx[k]) / (bx[k + 1] - bx[k])
        out = np.zeros((len(idx), 3))
        out[pos_own] = own_traj(a)
        out[pos_push] += (Sp[k] + tt * (Sp[k + 1] - Sp[k]))[:, None] * vdir[None, :]
        return out

    e.meshes[0] = MeshMotion(m0.part, idx, traj)


def corner_shared(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    """A lip-corner FAP (``shared = true``, ``side = "any"``): the inner (2.4/2.5) and outer (8.3/8.4)
    corner points lie about a millimetre apart, so a corner FAP that held its partner still would fold the
    skin between them at any sizeable value.  Instead the four FAPs of one corner (stretch and raise, inner
    and outer) share one weight: 1 around the corner (``corner_core`` from the midpoint of the two points),
    biharmonic fall-off to 0 at ``group_radius``, deep in the mouth and at the eye sockets; its fold-free
    envelope is computed per amplitude and direction (a round patch that widens with the value: the cheek
    and both lips follow).  The inner FAP's share is p_in(t) (:func:`_split`, t = d_in/(d_in + d_out) from
    the two points), the outer FAP's 1 − p_in: narrow at small values (each point moves 1 FAPU per unit, its
    partner little), even at large ones, and the inner and outer FAP at one value move the corner once."""
    g = eb.g
    fap = r["fap"]
    contour = r.get("contour", "inner")
    lead = r["lead"]
    partner = r["partner"]
    p_in_lab, p_out_lab = (lead, partner) if contour == "inner" else (partner, lead)
    a_in, a_out = eb.rig.fp(p_in_lab), eb.rig.fp(p_out_lab)
    c = 0.5 * (a_in + a_out)
    Rg = eb.L(r, "group_radius", "0.5 MW0")
    core = eb.L(r, "corner_core", "0.06 MW0")
    dc = np.linalg.norm(g.V - c, axis=1)
    active = g.main & (dc < Rg)
    one = active & (dc <= core) & ~g.eye_zone
    zero = active & ((dc > 0.85 * Rg) | g.eye_zone)
    zero |= active & g.interior & (g.V[:, 2] < g.mid[2] - eb.L(r, "depth", "0.3 MW0"))
    zero &= ~one
    key = ("cornerw", p_in_lab)
    if key not in eb._group_env:
        fi = np.concatenate([np.nonzero(one)[0], np.nonzero(zero)[0]])
        fv = np.concatenate([np.ones(int(one.sum())), np.zeros(int(zero.sum()))])
        eb._group_env[key] = W.harmonic(g.V, g.F, fi, fv, k=int(r.get("k", 2)), active=active)
    w = eb._group_env[key]
    d_in = np.linalg.norm(g.V - a_in, axis=1)
    d_out = np.linalg.norm(g.V - a_out, axis=1)
    t = d_in / np.maximum(d_in + d_out, 1e-12)
    sep = max(float(np.linalg.norm(a_in - a_out)), 1e-6)
    path = _path(r, fap, eb.unit[fap])

    def share(a: float) -> np.ndarray:
        p_in = _split(t, float(np.linalg.norm(path(a))), sep, UNFOLD_MARGIN)
        return p_in if contour == "inner" else 1.0 - p_in

    return eb._mesh_translate(r, w, fap, hat=share(0.0), share=share, group="corner:" + p_in_lab)
