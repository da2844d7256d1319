"""From recipes to motion: the shared machinery of the effect kinds (``kinds/``, one module per kind).

An :class:`Effect` is what one FAP does to the rig at amplitude a (model units for length FAPs, radians for
angle FAPs; a = P × FAPU_f, D3/D4):

* ``meshes``: per part, vertex indices (K,) and ``traj(a) -> (K, 3)`` displacement in the part's local
  (neutral) coordinates;
* ``transforms``: (group, fieldId, definition) with the D4 meaning: rotation axis+angle per unit a,
  translation per unit a, or scale definition.

:class:`EffectBuilder` holds the skin geometry and the helpers every kind uses (region weights, the fold-free
envelope, interval borders, the jaw weight); :func:`mpeg4fa.authoring.kinds.build` picks the kind's module from
the registry.  ``tables.py`` samples the trajectories at the interval borders (D2/D3).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import spec
from ..errors import ValidationError
from . import weights as W
from .lengths import length
from .paths import _path
from .rig import Rig, SkinGeometry

Traj = Callable[[float], np.ndarray]

#: at most this many relaxation passes per weight envelope (``EffectBuilder._envelope``)
UNFOLD_ITERATIONS = 400
#: the fall-off along the motion is at least this many times the largest check displacement
UNFOLD_MARGIN = 1.3
#: ... and across it at least this many times (a round patch rather than a narrow tongue of skin)
UNFOLD_ROUND = 0.8
#: (open_jaw, lips held) the chin moves fully from this many MW0 below the outer lower-lip contour
JAW_LIP_GAP = 0.2


@dataclass
class MeshMotion:
    part: str
    index: np.ndarray
    traj: Traj


@dataclass
class Effect:
    fap: int
    meshes: list[MeshMotion] = field(default_factory=list)
    transforms: list[tuple[str, int, np.ndarray]] = field(default_factory=list)
    borders: tuple[int, ...] = ()


class EffectBuilder:
    """The rig's skin geometry and the helpers the effect kinds build :class:`Effect` objects with."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        self.g = SkinGeometry(rig)
        self.fapu = self.g.fapu
        self.unit = spec.fap_unit_values(self.fapu)
        self._jaw_w: dict[bool, np.ndarray] = {}
        self._group_env: dict[tuple, np.ndarray] = {}      # lip groups: (group, amplitude, path) -> envelope

    # -- helpers -------------------------------------------------------------------------------------------
    def L(self, recipe: dict[str, Any], key: str, default: Any) -> float:
        return length(recipe.get(key, default), self.fapu, f"FAP {recipe['fap']} {key}")

    def _region_weight(self, r: dict[str, Any], lead: np.ndarray, *, extra_fixed: tuple = ()) -> np.ndarray:
        """Biharmonic (k) weight on the main skin: 1 in the core around the lead, 0 at the region border,
        at fixed feature points and on the excluded side of the lip plane."""
        g = self.g
        R = self.L(r, "radius", "0.4 MW0")
        core = self.L(r, "core", "0.04 MW0")
        d = np.linalg.norm(g.V - lead, axis=1)
        active = g.main & (d < R)
        side = r.get("side", "any")
        same = (g.side_val > 0) if side == "upper" else (g.side_val < 0) if side == "lower" else np.ones(g.n, bool)
        fixed_idx = [np.nonzero(active & (d <= core) & same)[0]]
        if len(fixed_idx[0]) == 0:
            fixed_idx = [np.array([int(np.argmin(np.where(g.main, d, np.inf)))])]
        vals = [np.ones(len(fixed_idx[0]))]
        zero = active & (d > 0.85 * R)
        zero |= active & ~same
        for lab in r.get("fixed", []):
            zero |= active & (g.dist(lab) <= max(core, 0.03 * self.fapu["MW0"]))
        for m in extra_fixed:
            zero |= active & m
        if r["kind"] != "eyelid":
            zero |= active & g.eye_zone
        zero &= ~np.isin(np.arange(g.n), fixed_idx[0])
        zi = np.nonzero(zero)[0]
        w = W.harmonic(g.V, g.F, np.concatenate([fixed_idx[0], zi]), np.concatenate([vals[0], np.zeros(len(zi))]),
                       k=int(r.get("k", 2)), active=active)
        if "hat" in r:
            w *= g.hat(list(r["hat"]), r["lead"])
        if r.get("profile", "smooth") == "smooth":
            w = W.smoothstep(w)
        return w

    def _mesh_translate(self, r: dict[str, Any], w: np.ndarray, fap: int, hat: np.ndarray | None = None,
                        share: Callable[[float], np.ndarray] | None = None, group: str | None = None,
                        hold: np.ndarray | None = None, fade: np.ndarray | None = None) -> Effect:
        """Translation of the skin by weight × the lead path.  ``hat`` (n,): the partition of unity along x
        that multiplies ``w``; the fold-free envelope widens ``w`` before the hat is applied, so FAPs of one
        partition used together still add up to one (widened) lip or brow instead of each dragging its own.
        ``group`` (lip groups): ``w`` is the weight the whole group shares, its envelope is computed once per
        group and amplitude; ``share(a)`` (n,) is this FAP's part of it at amplitude a (model units; the
        group's shares sum to 1 at every a, ``share(0)`` = ``hat``).  ``hold`` (n,) bool: vertices the
        fold-free widening never raises (the brows' eye-opening rim, ``rim_hold``); ``fade`` (n,) in [0, 1]:
        multiplies the widened weights (constant along the motion, so it adds no compression: ``fade_above``)."""
        g = self.g
        h = np.ones(g.n) if hat is None else hat
        wf = w * h
        # the lead point moves by exactly `amplitude` FAPU per unit of FAP value
        lead = self.rig.fp(r["lead"])
        d = np.linalg.norm(g.V - lead, axis=1)
        li = int(np.argmin(np.where(wf > 0, d, np.inf))) if (wf > 0).any() else -1
        scale = 1.0
        if li >= 0 and d[li] < 0.05 * self.fapu["MW0"] and wf[li] > 0.05:
            scale = 1.0 / wf[li]
        hs = scale * h
        w_pre = w
        w = np.minimum(w_pre * hs, 1.0)
        path = _path(r, fap, self.unit[fap])
        bulge0 = float(r.get("bulge", 0.0))
        borders = self._borders(r, fap, graded=bool(r.get("unfold", True)))
        unit = self.unit[fap]
        if not r.get("unfold", True):
            shapes = {bd: (w, bulge0) for bd in borders}
        else:
            # the fall-off widens with the amplitude (fold-free at every border up to the check amplitude of
            # validate.motion, that envelope beyond it); small values keep nearly the recipe's own weight, so
            # FAPs that form a partition of unity still add up where they are used together
            cap = {1: 0.0, -1: 0.0}
            for c in self._check_amps(fap):
                cap[1 if c > 0 else -1] = abs(c)
            cache: dict[float, tuple[np.ndarray, float]] = {}
            shapes = {}
            for bd in borders:
                a = bd * unit
                if a == 0:
                    shapes[bd] = (w, bulge0)
                    continue
                ae = float(np.sign(a)) * min(abs(a), cap[1 if a > 0 else -1] or abs(a))
                if ae not in cache:
                    eye = r["kind"] == "eyelid"
                    rnd = float(r.get("rounding", 1.0))
                    mg = float(r.get("margin", 0.0))
                    if group is not None and share is not None:      # a lip group's share (lipshare)
                        key = (group, ae, tuple(np.round(path(ae), 9)))
                        if key not in self._group_env:
                            self._group_env[key] = self._unfold(w_pre, path, [ae], allow_eye=eye, rounding=rnd)
                        we = np.minimum(self._group_env[key] * (scale * share(ae)), 1.0)
                    else:
                        we = self._unfold(w_pre, path, [ae], allow_eye=eye, rounding=rnd, margin=mg, hold=hold)
                        we = np.minimum(we * hs, 1.0)
                    if hat is not None and group is None:     # what the hat's own slope still folds
                        we = self._unfold(we, path, [ae], allow_eye=eye, rounding=rnd, margin=mg, hold=hold)
                    elif group is not None:     # a share's last flips: raised just enough, along the motion
                        frozen = ~g.main | (np.zeros(g.n, bool) if eye else g.eye_zone)
                        we = self._envelope(we, [np.broadcast_to(path(ae), (g.n, 3))], frozen, margin=1.02)
                    bulge = bulge0
                    for i in range(5):       # the normal bulge is not part of the envelope: weaken it
                        if not bulge or not self._turns_over(we, path, bulge, [ae]):
                            break
                        bulge = 0.5 * bulge if i < 3 else 0.0
                    if fade is not None:       # (the product's last flips on skew triangles: raised again)
                        we = self._unfold(we * fade, path, [ae], allow_eye=eye, rounding=0.0, margin=mg, hold=hold)
                    cache[ae] = (we, bulge)
                shapes[bd] = cache[ae]
        wall = np.max(np.stack([sh[0] for sh in shapes.values()]), axis=0)
        idx = np.nonzero(wall > 1e-3)[0]
        nrm = g.normals[idx]
        samples = []
        for bd in borders:
            we, bulge = shapes[bd]
            ww = we[idx]
            d = path(bd * unit)
            out = ww[:, None] * d[None, :]
            if bulge:
                out = out + (bulge * np.linalg.norm(d) * 4.0 * ww * (1.0 - ww))[:, None] * nrm
            samples.append(out)
        bx = np.asarray(borders, np.float64) * unit
        S = np.stack(samples)                                    # (N, K, 3) at the borders

        def traj(a: float, bx=bx, S=S) -> np.ndarray:
            """Piecewise linear between the border shapes (what the table stores, D2), extended linearly."""
            k = int(np.clip(np.searchsorted(bx, a) - 1, 0, len(bx) - 2))
            t = (a - bx[k]) / (bx[k + 1] - bx[k])
            return S[k] + t * (S[k + 1] - S[k])

        return Effect(fap, [MeshMotion(self.rig.skin.name, idx, traj)], borders=borders)

    def _unfold(self, w: np.ndarray, path: Callable[[float], np.ndarray], amps: list[float],
                allow_eye: bool = False, rounding: float = 1.0, margin: float = 0.0,
                hold: np.ndarray | None = None) -> np.ndarray:
        """Fold-free envelope of a weight (n,) for the translation ``w(x) D``.

        A triangle turns over when ``1 + D·∇w < 0`` (∇w: the weight's gradient on the triangle): the weight
        falls off along D faster than 1/|D|.  With D = ``path(a)`` the lead displacement at each amplitude a of
        ``amps`` (model units), the weight is raised (never lowered) until
        ``D·∇w >= -1/UNFOLD_MARGIN`` on every triangle: per offending triangle, the vertex whose rise helps
        most goes up by what is missing, repeated to a fixed point (a max-plus dilation along the motion).
        So the fall-off becomes at least ``UNFOLD_MARGIN |D|`` long along D and stays as it was across it.
        Across the motion the weight may fall by at most 1 per ``rounding × UNFOLD_ROUND × |D|`` (rounding 0:
        no such limit).  Lid shells and (except for eyelid FAPs) the eye sockets are never raised.  ``margin``
        (> 0) replaces ``UNFOLD_MARGIN`` (recipe key ``margin``: a longer fall-off, less compression); ``hold``
        (n,) bool vertices are never raised either."""
        g = self.g
        disps = [np.broadcast_to(path(a), (g.n, 3)) for a in amps]
        frozen = ~g.main | (np.zeros(g.n, bool) if allow_eye else g.eye_zone)
        if hold is not None:
            frozen = frozen | hold
        iso = rounding * UNFOLD_ROUND * max(float(np.linalg.norm(d[0])) for d in disps)
        return self._envelope(w, disps, frozen, iso=iso, margin=margin)

    def _check_amps(self, fap: int) -> list[float]:
        """The amplitudes (model units or radians) at which ``validate.motion`` checks FAP ``fap``."""
        from ..validate.motion import check_amplitude

        f = spec.fap(fap)
        amp = check_amplitude(fap) * self.unit[fap]
        return [s * amp for s in ((1.0,) if f.unidirectional else (1.0, -1.0))]

    def _envelope(self, w: np.ndarray, disps: list[np.ndarray], frozen: np.ndarray, iso: float = 0.0,
                  margin: float = 0.0) -> np.ndarray:
        """Raise the weight (n,) until the motions ``w_v D_v`` (each D (n, 3): the displacement at full
        weight) turn no skin triangle over (see ``_unfold``); ``frozen`` (n,) vertices keep their weight.  With
        ``iso`` > 0 (model units) the weight also falls by at most 1 per ``iso`` along any edge, so a large motion
        moves a round patch, not a narrow tongue of skin; that rounding never raises a weight faster than a
        fold-free slope from a frozen vertex.  ``margin`` overrides ``UNFOLD_MARGIN``."""
        g = self.g
        F = g.F
        grads = g.hat_gradients                               # (m, 3, 3): ∇φ_i per triangle and corner
        cs = []
        for D in disps:
            d = D[F].mean(axis=1)                             # (m, 3): the triangle's motion at full weight
            c = np.einsum("mij,mj->mi", grads, d)             # (m, 3): D·∇φ_i
            cs.append((c, np.where(frozen[F], -np.inf, c)))
        w = w.copy()
        lim = 1.0 / (margin or UNFOLD_MARGIN)
        if iso > 0:
            E = g.edges
            elen = np.linalg.norm(g.V[E[:, 1]] - g.V[E[:, 0]], axis=1)
            drop = elen / iso
            # the rounding never piles weight against a frozen zone faster than a fold-free slope
            dmax = max(float(np.max(np.linalg.norm(D, axis=1))) for D in disps)
            rise = elen / max(UNFOLD_MARGIN * dmax, 1e-12)
            cap = np.where(frozen, w, np.inf)
            for _ in range(UNFOLD_ITERATIONS):
                c2 = cap.copy()
                np.minimum.at(c2, E[:, 1], cap[E[:, 0]] + rise)
                np.minimum.at(c2, E[:, 0], cap[E[:, 1]] + rise)
                if np.array_equal(c2, cap):
                    break
                cap = c2
        for _ in range(UNFOLD_ITERATIONS):
            need = np.zeros(g.n)
            if iso > 0:
                np.maximum.at(need, E[:, 1], w[E[:, 0]] - drop)
                np.maximum.at(need, E[:, 0], w[E[:, 1]] - drop)
                need = np.minimum(need, cap)
                need[frozen] = 0.0
            for c, cfree in cs:
                gsum = np.einsum("ij,ij->i", w[F], c)
                bad = np.nonzero(gsum < -lim)[0]
                if len(bad) == 0:
                    continue
                cb = np.where(w[F[bad]] >= 1.0 - 1e-9, -np.inf, cfree[bad])     # capped corners cannot rise
                k = np.argmax(cb, axis=1)
                ck = cb[np.arange(len(bad)), k]
                ok = np.isfinite(ck) & (ck > 1e-12)
                bad, k, ck = bad[ok], k[ok], ck[ok]
                vid = F[bad, k]
                target = w[vid] + (-lim - gsum[bad]) / ck
                np.maximum.at(need, vid, target)
            new = np.minimum(np.maximum(w, need), 1.0)
            if np.max(new - w, initial=0.0) < 1e-6:
                break
            w = new
        return w

    def _turns_over(self, w: np.ndarray, path: Callable[[float], np.ndarray], bulge: float,
                    amps: list[float]) -> bool:
        """Whether a skin triangle turns over at these amplitudes with this weight (n,) and bulge."""
        g = self.g
        F = g.F
        n0 = np.cross(g.V[F[:, 1]] - g.V[F[:, 0]], g.V[F[:, 2]] - g.V[F[:, 0]])
        for a in amps:
            d = path(a)
            V1 = g.V + w[:, None] * d[None, :] + (bulge * np.linalg.norm(d) * 4.0 * w * (1.0 - w))[:, None] * g.normals
            n1 = np.cross(V1[F[:, 1]] - V1[F[:, 0]], V1[F[:, 2]] - V1[F[:, 0]])
            if (np.einsum("ij,ij->i", n0, n1) < 0).any():
                return True
        return False

    def _borders(self, r: dict[str, Any], fap: int, graded: bool = False) -> tuple[int, ...]:
        """Interval borders: the recipe's, or the documented range and segment ends; ``graded`` adds a
        quarter and the whole check amplitude of ``validate.motion`` in each sign (the fall-off widens there)."""
        if "borders" in r:
            b = tuple(int(x) for x in r["borders"])
        else:
            from ..validate.motion import check_amplitude

            f = spec.fap(fap)
            lo, hi = f.documented_range
            inner = {int(s["to"]) for s in r.get("segments", [])}
            if "press_from" in r:       # shared lips: the other lip is pushed from there on (lipshare)
                inner.add(int(r["press_from"]))
            if graded:
                c = int(check_amplitude(fap))
                inner |= {v for v in (c // 4, c, -c // 4, -c) if lo < v < hi}
            b = tuple(sorted({int(lo), 0, int(hi), *inner}))
        if list(b) != sorted(set(b)) or b.count(0) != 1 or len(b) < 2:
            raise ValidationError(f"FAP {fap}: interval borders {list(b)} must increase and hold exactly one 0 (D2)")
        return b

    # -- jaw (open_jaw and the jaw translations) ---------------------------------------------------------------------------------------------------
    def jaw_weight(self, lips_follow: bool) -> np.ndarray:
        if lips_follow in self._jaw_w:
            return self._jaw_w[lips_follow]
        g = self.g
        p = self.rig.fp
        mw = self.fapu["MW0"]
        V = g.V
        chin = p("2.1")
        seg_a, seg_b = p("2.1"), p("2.10")
        ab = seg_b - seg_a
        h = np.clip((V - seg_a) @ ab / (ab @ ab), 0, 1)
        dchin = np.linalg.norm(V - (seg_a + h[:, None] * ab), axis=1)
        lower = g.side_val < 0
        one = g.main & lower & (dchin < 0.28 * mw)
        one |= g.main & lower & g.interior & (V[:, 2] < g.mid[2] - 0.3 * mw)
        zero = g.main & (V[:, 1] > p("9.15")[1])
        zero |= g.main & (g.side_val > 0) & ~((g.interior) & (V[:, 1] < g.mid[1]))
        pivot = self.rig.jaw_pivot if self.rig.jaw_pivot is not None else self.estimate_pivot()
        zero |= g.main & (V[:, 2] < pivot[2] - 0.1 * mw)
        zero |= g.main & (V[:, 1] < chin[1] - 0.45 * mw) & (V[:, 2] < chin[2] - 0.9 * mw)
        if not lips_follow:
            lo_in = g.contour_y(["2.4", "2.8", "2.3", "2.9", "2.5"])
            lo_out = g.contour_y(["8.3", "8.7", "8.2", "8.8", "8.4"])
            x, y = V[:, 0], V[:, 1]
            xc = max(abs(p("8.3")[0]), abs(p("8.4")[0]))
            t = (y - lo_in(x)) / np.minimum(lo_out(x) - lo_in(x), -1e-6)
            zero |= g.main & lower & ~g.interior & (np.abs(x) < xc) & (t >= -0.2) & (t <= 1.0)
            # the lip stays: the chin moves fully only from JAW_LIP_GAP below the outer lip contour, so the
            # skin between them stretches smoothly (not one row of triangles) over the lowered teeth
            one &= g.interior | (lo_out(x) - y > JAW_LIP_GAP * mw)
        one &= ~zero
        fi = np.concatenate([np.nonzero(one)[0], np.nonzero(zero)[0]])
        fv = np.concatenate([np.ones(int(one.sum())), np.zeros(int(zero.sum()))])
        w = W.smoothstep(W.harmonic(V, g.F, fi, fv, k=2, active=g.main))
        self._jaw_w[lips_follow] = w
        return w

    def estimate_pivot(self) -> np.ndarray:
        p = self.rig.fp
        ear = 0.25 * (p("10.7") + p("10.8") + p("10.9") + p("10.10"))
        return np.array([0.0, ear[1], ear[2] + 0.12 * self.fapu["ES0"]])

    def jaw_rates(self) -> tuple[np.ndarray, float, np.ndarray]:
        """(pivot, radians per model unit of open_jaw, translation per model unit) such that the chin
        drops by about a when the jaw opens by a (FAP 3)."""
        pivot = self.rig.jaw_pivot if self.rig.jaw_pivot is not None else self.estimate_pivot()
        chin = self.rig.fp("2.1")
        rel = chin - pivot
        rate = 1.0 / max(abs(rel[2]), 1e-6)
        # the condyle glides forward as the jaw opens: the chin moves mostly down, a little back
        fwd = max(abs(rel[1]) * rate - 0.35, 0.0)
        return pivot, rate, np.array([0.0, 0.0, fwd])
