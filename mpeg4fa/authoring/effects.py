"""From recipes to motion: per FAP, the trajectory of every affected vertex and the Transform changes.

An :class:`Effect` is what one FAP does to the rig at amplitude a (model units for length FAPs, radians for
angle FAPs; a = P × FAPU_f, D3/D4):

* ``meshes``: per part, vertex indices (K,) and ``traj(a) -> (K, 3)`` displacement in the part's local
  (neutral) coordinates;
* ``transforms``: (group, fieldId, definition) with the D4 meaning: rotation axis+angle per unit a,
  translation per unit a, or scale definition.

``tables.py`` samples the trajectories at the interval borders (D2/D3).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import spec
from ..errors import ValidationError
from . import weights as W
from .recipes import length
from .rig import Rig, SkinGeometry

Traj = Callable[[float], np.ndarray]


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


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float)
    axis = axis / np.linalg.norm(axis)
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def _rot_many(P: np.ndarray, centre: np.ndarray, axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotate each point about ``centre``/``axis`` by its own angle (Rodrigues), (K, 3)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    v = P - centre
    c = np.cos(angles)[:, None]
    s = np.sin(angles)[:, None]
    return centre + v * c + np.cross(k, v) * s + k * (v @ k)[:, None] * (1 - c)


def _direction(recipe: dict[str, Any], fap: int) -> np.ndarray:
    d = recipe.get("direction")
    if d is None or isinstance(d, str):
        vec = spec.fap(fap).direction if d is None else {
            "up": (0, 1, 0), "down": (0, -1, 0), "left": (1, 0, 0), "right": (-1, 0, 0), "forward": (0, 0, 1),
            "back": (0, 0, -1)}.get(d)
        if vec is None:
            raise ValidationError(f"FAP {fap}: recipe needs a direction vector")
        return np.asarray(vec, float)
    v = np.asarray(d, float)
    if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) == 0:
        raise ValidationError(f"FAP {fap}: direction must be a non-zero [x, y, z]")
    return v / np.linalg.norm(v)


def _path(recipe: dict[str, Any], fap: int, fapu_f: float) -> Callable[[float], np.ndarray]:
    """G(a): the lead point's displacement (model units) at amplitude a, from ``direction`` and the optional
    non-linear ``segments`` (each: ``to`` = FAP value where it ends, ``direction``, ``scale``)."""
    d0 = _direction(recipe, fap) * float(recipe.get("amplitude", 1.0))
    segs = recipe.get("segments", [])
    if not segs:
        return lambda a: d0 * a
    pieces = []          # (start a, end a, slope vector) for a >= 0 side
    start = 0.0
    for seg in segs:
        end = float(seg["to"]) * fapu_f
        dv = _direction({"direction": seg.get("direction", recipe.get("direction"))}, fap)
        pieces.append((start, end, dv * float(seg.get("scale", 1.0)) * float(recipe.get("amplitude", 1.0))))
        start = end
    last = pieces[-1][2]

    def g(a: float) -> np.ndarray:
        if a <= 0:
            return d0 * a
        out = np.zeros(3)
        for lo, hi, sl in pieces:
            if a > lo:
                out += sl * (min(a, hi) - lo)
        if a > pieces[-1][1]:
            out += last * (a - pieces[-1][1])
        return out

    return g


class EffectBuilder:
    """Builds :class:`Effect` objects for a rig from resolved recipes."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        self.g = SkinGeometry(rig)
        self.fapu = self.g.fapu
        self.unit = spec.fap_unit_values(self.fapu)
        self._jaw_w: dict[bool, np.ndarray] = {}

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

    def _mesh_translate(self, r: dict[str, Any], w: np.ndarray, fap: int) -> Effect:
        g = self.g
        # the lead point moves by exactly `amplitude` FAPU per unit of FAP value
        lead = self.rig.fp(r["lead"])
        d = np.linalg.norm(g.V - lead, axis=1)
        li = int(np.argmin(np.where(w > 0, d, np.inf))) if (w > 0).any() else -1
        if li >= 0 and d[li] < 0.05 * self.fapu["MW0"] and w[li] > 0.05:
            w = w / w[li]
        idx = np.nonzero(w > 1e-3)[0]
        ww = w[idx]
        path = _path(r, fap, self.unit[fap])
        bulge = float(r.get("bulge", 0.0))
        nrm = g.normals[idx]
        bump = 4.0 * ww * (1.0 - ww) if bulge else None

        def traj(a: float, ww=ww, nrm=nrm, bump=bump) -> np.ndarray:
            d = path(a)
            out = ww[:, None] * d[None, :]
            if bulge:
                out = out + (bulge * np.linalg.norm(d) * bump)[:, None] * nrm
            return out

        return Effect(fap, [MeshMotion(self.rig.skin.name, idx, traj)], borders=self._borders(r, fap))

    def _borders(self, r: dict[str, Any], fap: int) -> tuple[int, ...]:
        if "borders" in r:
            b = tuple(int(x) for x in r["borders"])
        else:
            f = spec.fap(fap)
            lo, hi = f.documented_range
            inner = sorted({int(s["to"]) for s in r.get("segments", [])})
            b = tuple(sorted({int(lo), 0, int(hi), *inner}))
        if list(b) != sorted(set(b)) or b.count(0) != 1 or len(b) < 2:
            raise ValidationError(f"FAP {fap}: interval borders {list(b)} must increase and hold exactly one 0 (D2)")
        return b

    # -- kinds ---------------------------------------------------------------------------------------------
    def build(self, r: dict[str, Any]) -> Effect:
        kind = r["kind"]
        return getattr(self, "_k_" + kind)(r)

    def _k_skin(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        lead = self.rig.fp(r["lead"])
        w = self._region_weight(r, lead)
        return self._mesh_translate(r, w, fap)

    def _k_band(self, r: dict[str, Any]) -> Effect:
        """A feature line (e.g. an eyebrow, through the ``curve`` points) that moves as a band: weight 1 on the
        line, biharmonic fall-off to 0 at ``above``/``below`` from it and at the eye sockets, times the hat
        partition along x (so that neighbouring FAPs with equal values move the band evenly)."""
        g = self.g
        fap = r["fap"]
        curve = list(r["curve"])
        pts = np.array([self.rig.fp(lab) for lab in curve])
        order = np.argsort(pts[:, 0])
        xs, ys = pts[order, 0], pts[order, 1]
        x = g.V[:, 0]
        side = np.sign(np.mean(xs)) if abs(np.mean(xs)) > 1e-9 else 0.0
        dy = g.V[:, 1] - np.interp(x, xs, ys)
        above = self.L(r, "above", "0.95 ES0")
        below = self.L(r, "below", "0.35 ES0")
        width = self.L(r, "width", "0.05 ES0")
        reach = self.L(r, "reach", "0.25 ES0")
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
        if "hat" in r:
            w *= g.hat(list(r["hat"]), r["lead"])
        return self._mesh_translate(r, w, fap)

    def _k_lip(self, r: dict[str, Any]) -> Effect:
        """Lip FAPs: the lip band between the inner and outer contour carries a vertical profile (inner FAPs
        move the lip edge, outer FAPs the vermilion border, so equal values move the whole lip), a hat
        partition along x, and a biharmonic fall-off outside the lip."""
        g = self.g
        fap = r["fap"]
        lead_lab = r["lead"]
        lead = self.rig.fp(lead_lab)
        contour = r.get("contour", "inner")
        side = r["side"]
        R = self.L(r, "radius", "0.4 MW0")
        core = self.L(r, "core", "0.04 MW0")
        d = np.linalg.norm(g.V - lead, axis=1)
        active = g.main & (d < R)
        up_in = g.contour_y(["2.4", "2.6", "2.2", "2.7", "2.5"])
        up_out = g.contour_y(["8.3", "8.5", "8.1", "8.6", "8.4"])
        lo_in = g.contour_y(["2.4", "2.8", "2.3", "2.9", "2.5"])
        lo_out = g.contour_y(["8.3", "8.7", "8.2", "8.8", "8.4"])
        x, y = g.V[:, 0], g.V[:, 1]
        xc = max(abs(self.rig.fp("8.3")[0]), abs(self.rig.fp("8.4")[0]))
        lipvol = g.V[:, 2] > g.mid[2] - self.L(r, "lip_depth", "0.2 MW0")
        inlips = lipvol & (np.abs(x) < xc)
        t_up = (y - up_in(x)) / np.maximum(up_out(x) - up_in(x), 1e-6)
        t_lo = (y - lo_in(x)) / np.minimum(lo_out(x) - lo_in(x), -1e-6)
        upper = g.side_val > 0
        t = np.where(upper, t_up, t_lo)
        t = np.clip(t, 0.0, None)
        band = inlips & (t <= 1)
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
            sel &= np.abs(x - g.mid[0]) < abs(lead[0] - g.mid[0]) - 0.1 * self.fapu["MW0"]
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
            zero |= active & g.interior & (g.V[:, 2] < g.mid[2] - self.L(r, "depth", "0.3 MW0"))
        elif side != "any":
            zero |= active & g.interior & ~inlips
        else:
            zero |= active & g.interior & (g.V[:, 2] < g.mid[2] - self.L(r, "depth", "0.45 MW0"))
        zero |= active & g.eye_zone
        fcore = self.L(r, "fixed_core", "0.03 MW0")
        for lab in r.get("fixed", []):
            zero |= active & (g.dist(lab) <= fcore)
        zero &= ~np.isin(np.arange(g.n), fixed[0])
        zero &= ~np.isin(np.arange(g.n), np.concatenate(fixed))
        zi = np.nonzero(zero)[0]
        fi = np.concatenate(fixed + [zi])
        fv = np.concatenate(vals + [np.zeros(len(zi))])
        w = W.harmonic(g.V, g.F, fi, fv, k=int(r.get("k", 2)), active=active)
        if "hat" in r:
            w *= g.hat(list(r["hat"]), lead_lab)
        return self._mesh_translate(r, w, fap)

    # jaw ---------------------------------------------------------------------------------------------------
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

    def _k_jaw_rotate(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        pivot, rate, tr = self.jaw_rates()
        w = self.jaw_weight(bool(r.get("lips_follow", False)))
        idx = np.nonzero(w > 1e-3)[0]
        ww = w[idx]
        P0 = self.g.V[idx]
        ax = np.array([1.0, 0.0, 0.0])

        def traj(a: float, ww=ww, P0=P0) -> np.ndarray:
            moved = _rot_many(P0, pivot, ax, ww * rate * a)
            return moved - P0 + (ww[:, None] * tr[None, :]) * a

        e = Effect(fap, [MeshMotion(self.rig.skin.name, idx, traj)], borders=self._borders(r, fap))
        if any(p.group == "jaw" for p in self.rig.parts):
            e.transforms.append(("jaw", 1, np.array([1.0, 0.0, 0.0, rate])))
            e.transforms.append(("jaw", 3, tr.copy()))
        return e

    def _k_jaw_translate(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        w = self.jaw_weight(True)
        e = self._mesh_translate(r, w, fap)
        if any(p.group == "jaw" for p in self.rig.parts):
            e.transforms.append(("jaw", 3, _direction(r, fap) * float(r.get("amplitude", 1.0))))
        return e

    # eyes --------------------------------------------------------------------------------------------------
    def _k_eyelid(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        upper = spec.fap(fap).positive_motion == "down"
        side = 1 if r["lead"] in ("3.1", "3.3") else -1
        lids = [li for li in self.rig.lids if li.upper == upper and li.side == side]
        borders = self._borders(r, fap)
        if not lids:
            return self._eyelid_fallback(r, upper, side, borders)
        li = lids[0]
        irisd0 = self.fapu["IRISD0"]
        # per vertex: the column's margin moves in y linearly with a, from its own neutral margin height
        # towards the other lid's neutral margin; a = IRISD0 brings the centre column's margin there.
        s_own = np.sin(li.own_margin)
        s_oth = np.sin(li.other_margin)
        span = np.maximum((s_own - s_oth) * (1.0 if upper else -1.0), 0.0)
        sign = -1.0 if upper else 1.0
        th0, ph, rad = li.theta, li.phi, li.radius
        c = li.centre
        P0 = self.rig.skin.vertices[li.index]

        def traj(a: float) -> np.ndarray:
            s = a / irisd0                       # 1 = the centre column reaches the other lid's margin
            target = np.clip(s_own + sign * s * span, -1.0, 1.0)
            th = th0 + (np.arcsin(target) - li.own_margin)
            dirs = np.stack([np.sin(ph * li.side) * np.cos(th), np.sin(th), np.cos(ph * li.side) * np.cos(th)], -1)
            return c + dirs * rad[:, None] - P0

        return Effect(fap, [MeshMotion(self.rig.skin.name, li.index, traj)], borders=borders)

    def _eyelid_fallback(self, r: dict[str, Any], upper: bool, side: int, borders) -> Effect:
        """A mesh without lid shells: rotate a region around the lid point about the eye centre."""
        fap = r["fap"]
        lead = self.rig.fp(r["lead"])
        pupil = self.rig.fp("3.5" if side > 0 else "3.6")
        irisd0 = self.fapu["IRISD0"]
        centre = pupil - np.array([0.0, 0.0, 1.0 * irisd0])
        rel = lead - centre
        rr = np.linalg.norm(rel)
        r2 = dict(r)
        r2.setdefault("radius", "0.9 IRISD0")
        w = self._region_weight(r2, lead)
        idx = np.nonzero(w > 1e-3)[0]
        ww = w[idx]
        P0 = self.g.V[idx]
        ax = np.array([1.0, 0.0, 0.0])
        # angle per unit a (model units of lid travel) along the arc
        rate = 1.0 / max(rr, 1e-6) * (1 if upper else -1)

        def traj(a: float) -> np.ndarray:
            return _rot_many(P0, centre, ax, ww * rate * a) - P0

        return Effect(fap, [MeshMotion(self.rig.skin.name, idx, traj)], borders=borders)

    def _eye_mesh_fallback(self, r: dict[str, Any], side: int, motion: str, axis: np.ndarray) -> Effect:
        fap = r["fap"]
        pupil = self.rig.fp("3.5" if side > 0 else "3.6")
        irisd0 = self.fapu["IRISD0"]
        centre = pupil - np.array([0.0, 0.0, irisd0])
        d = np.linalg.norm(self.g.V - pupil, axis=1)
        w = W.smoothstep(1.0 - d / (0.75 * irisd0)) * self.g.main
        idx = np.nonzero(w > 1e-3)[0]
        ww = w[idx]
        P0 = self.g.V[idx]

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

        return Effect(fap, [MeshMotion(self.rig.skin.name, idx, traj)], borders=self._borders(r, fap))

    def _eye_side(self, r: dict[str, Any]) -> int:
        return 1 if r["lead"] == "3.5" else -1

    def _k_eyeball_rotate(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        side = self._eye_side(r)
        axis = np.array([0.0, 1.0, 0.0]) if spec.fap(fap).positive_motion == "left" else np.array([1.0, 0.0, 0.0])
        group = "eye_l" if side > 0 else "eye_r"
        if not any(p.group == group for p in self.rig.parts):
            return self._eye_mesh_fallback(r, side, "rotate", axis)
        return Effect(fap, transforms=[(group, 1, np.array([*axis, 1.0]))], borders=self._borders(r, fap))

    def _k_eyeball_thrust(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        side = self._eye_side(r)
        group = "eye_l" if side > 0 else "eye_r"
        axis = np.array([0.0, 0.0, 1.0])
        if not any(p.group == group for p in self.rig.parts):
            return self._eye_mesh_fallback(r, side, "translate", axis)
        return Effect(fap, transforms=[(group, 3, axis * float(r.get("amplitude", 1.0)))],
                      borders=self._borders(r, fap))

    def _k_pupil(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        side = self._eye_side(r)
        group = "pupil_l" if side > 0 else "pupil_r"
        if not any(p.group == group for p in self.rig.parts):
            return self._eye_mesh_fallback(r, side, "pupil", np.zeros(3))
        part = next(p for p in self.rig.parts if p.group == group)
        c = self.rig.pupil_centres[side]
        diam = 2.0 * float(np.max(np.linalg.norm((part.vertices - c)[:, :2], axis=1)))
        # D4 scale: factor 1 + a (scaleDef - 1): the pupil diameter grows by a (model units)
        k = float(r.get("amplitude", 1.0)) / diam
        return Effect(fap, transforms=[(group, 2, np.array([1.0 + k, 1.0 + k, 1.0]))], borders=self._borders(r, fap))

    def _k_head_rotate(self, r: dict[str, Any]) -> Effect:
        """The Head Transform turns about 7.1; with ``neck`` set, a mesh table turns the lower neck back by
        the opposite angle (weight 0 at 7.1, 1 at the neck's cut), so the neck base stays in place."""
        fap = r["fap"]
        motion = spec.fap(fap).positive_motion
        axis = np.array({"down": (1.0, 0.0, 0.0), "left": (0.0, 1.0, 0.0), "right": (0.0, 0.0, 1.0)}[motion])
        e = Effect(fap, transforms=[("head", 1, np.array([*axis, 1.0]))], borders=self._borders(r, fap))
        if r.get("neck", False):
            g = self.g
            c = self.rig.fp("7.1")
            # below a plane from under the chin (2.1) back to the nape (level with 7.1, behind it)
            es = self.fapu["ES0"]
            chin = self.rig.fp("2.1")
            p0 = np.array([0.0, chin[1] - 0.08 * es, chin[2]])
            p1 = np.array([0.0, c[1] - 0.15 * es, c[2] - 0.8 * es])
            dv = p1 - p0
            n = np.array([0.0, dv[2], -dv[1]])
            n /= np.linalg.norm(n)
            if n[1] < 0:
                n = -n
            below = -(g.V - p0) @ n
            w = W.smoothstep(below / self.L(r, "neck_fade", "0.9 ES0")) * g.main
            idx = np.nonzero(w > 1e-3)[0]
            ww = w[idx]
            P0 = g.V[idx]

            def traj(a: float) -> np.ndarray:
                return _rot_many(P0, c, axis, -ww * a) - P0

            e.meshes.append(MeshMotion(self.rig.skin.name, idx, traj))
        return e

    # tongue ------------------------------------------------------------------------------------------------
    def _tongue(self) -> tuple[str, np.ndarray] | None:
        p = self.rig.by_role("tongue")
        return (p.name, p.vertices) if p is not None else None

    def _tongue_weight(self, r: dict[str, Any], V: np.ndarray) -> np.ndarray:
        lead = self.rig.fp(r["lead"])
        R = self.L(r, "radius", "0.4 MW0")
        d = np.linalg.norm(V - lead, axis=1)
        return W.smoothstep(1.0 - d / R)

    def _k_tongue(self, r: dict[str, Any]) -> Effect:
        fap = r["fap"]
        t = self._tongue()
        if t is None:
            return self._k_skin(r)
        name, V = t
        w = self._tongue_weight(r, V)
        idx = np.nonzero(w > 1e-3)[0]
        ww = w[idx]
        path = _path(r, fap, self.unit[fap])

        def traj(a: float) -> np.ndarray:
            return ww[:, None] * path(a)[None, :]

        return Effect(fap, [MeshMotion(name, idx, traj)], borders=self._borders(r, fap))

    def _k_tongue_roll(self, r: dict[str, Any]) -> Effect:
        """Sides roll up about the tongue's long axis (through 6.2, along z): concave upward (FAP 47)."""
        fap = r["fap"]
        t = self._tongue()
        if t is None:
            r2 = dict(r, direction="up")
            return self._k_skin(r2)
        name, V = t
        c = self.rig.fp("6.2")
        half = 0.5 * abs(self.rig.fp("6.3")[0] - self.rig.fp("6.4")[0])
        x = V[:, 0] - c[0]
        w = W.smoothstep(np.abs(x) / max(half, 1e-6))
        idx = np.nonzero(w > 1e-3)[0]
        P0 = V[idx]
        sgn = np.sign(x[idx])
        ww = w[idx]
        ax = np.array([0.0, 0.0, 1.0])

        def traj(a: float) -> np.ndarray:
            return _rot_many(P0, c, ax, sgn * ww * a) - P0

        return Effect(fap, [MeshMotion(name, idx, traj)], borders=self._borders(r, fap))
