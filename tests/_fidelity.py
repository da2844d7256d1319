"""Measurements of the default face's fidelity to the FAP definitions (issue #19), shared by the fidelity and
extremes tests and tools/gallery.py: FAPU ratios of feature-point motion, and per-frame mesh quality figures
(flips, principal stretches, skin inside teeth or eyeballs).  Computed through the project's own decoder
(``mpeg4fa.animate.deform_frame``); expected values come from faps.csv (direction, units) and D1 (FAPU)."""

from __future__ import annotations

import numpy as np

from mpeg4fa import spec

#: the FAPs that translate a feature point (all low-level FAPs but the AU rotations, pupils and tongue roll)
TRANSLATIONAL = [f.id for f in spec.faps() if f.id >= 3 and f.direction is not None and f.units != "AU"]
#: the feature point a FAP moves (faps.csv fdp_point; the ear pulls name the ear's side points)
LEAD = {67: "10.3", 68: "10.4"}


def deform(model, faps) -> list[np.ndarray]:
    from mpeg4fa.animate import deform_frame

    return [np.asarray(p, np.float64) for p in deform_frame(model, faps)]


def fp_where(model) -> dict[str, tuple[int, int]]:
    """label -> (mesh instance, vertex) where the FDP point is a mesh vertex at neutral."""
    neutral = deform(model, {})
    P = np.asarray(model.feature_points, np.float64) if hasattr(model, "feature_points") else None
    out = {}
    for fp in spec.feature_points():
        p = P[fp.fdp_index]
        best = None
        for mi, V in enumerate(neutral):
            d = np.linalg.norm(V - p, axis=1)
            i = int(np.argmin(d))
            if d[i] < 1e-3 and (best is None or d[i] < best[2]):
                best = (mi, i, d[i])
        if best is not None:
            out[fp.label] = best[:2]
    return out


def unit(model, fap_id: int) -> float:
    """Model units per FAP unit (FAPU distance / 1024, D1)."""
    return model.fapu[spec.fap(fap_id).units + "0"] / 1024.0


def point_motion(model, where, faps: dict[int, float], label: str, neutral=None) -> np.ndarray:
    """(3,) displacement of feature point ``label`` under the FAP values ``faps``."""
    neutral = deform(model, {}) if neutral is None else neutral
    mi, i = where[label]
    return deform(model, faps)[mi][i] - neutral[mi][i]


def ratio(model, where, fap_id: int, value: float, neutral=None) -> float:
    """Displacement of the FAP's own point along its faps.csv direction ÷ (value × FAPU)."""
    f = spec.fap(fap_id)
    moved = point_motion(model, where, {fap_id: value}, LEAD.get(fap_id, f.fdp_point), neutral)
    return float(moved @ np.asarray(f.direction, np.float64)) / (value * unit(model, fap_id))


def fidelity_table(model, values=(100.0, 200.0)) -> dict[int, dict[float, float]]:
    """{fap: {value: ratio}} for every translational FAP at ±values (+ only for unidirectional FAPs)."""
    where = fp_where(model)
    neutral = deform(model, {})
    out = {}
    for n in TRANSLATIONAL:
        f = spec.fap(n)
        vals = [v for v in values] + ([] if f.unidirectional else [-v for v in values])
        out[n] = {v: ratio(model, where, n, v, neutral) for v in vals}
    return out


def format_table(table: dict[int, dict[float, float]]) -> str:
    """Markdown table: FAP, name, ratio at each value."""
    cols = sorted({v for r in table.values() for v in r}, key=lambda v: (v < 0, abs(v)))
    head = "| FAP | name | " + " | ".join(f"{v:+.0f}" for v in cols) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 2)]
    for n, r in table.items():
        lines.append(f"| {n} | {spec.fap(n).name} | " + " | ".join(f"{r[v]:.2f}" if v in r else "–" for v in cols)
                     + " |")
    return "\n".join(lines)


# -- extremes ------------------------------------------------------------------------------------------------
#: the contact sheet's range (issue #19): ±512 units, open_jaw 0..1080, ±40000 AU for rotations
SHEET_RANGE = 512.0
JAW_RANGE = 1080.0
AU_RANGE = 40000.0
#: principal stretch / edge length ratio bounds outside the lips' contact rim
STRETCH_BOUNDS = (0.3, 2.5)
#: the lips' contact rim: skin within this many MW0 of the neutral inner lip contour
RIM = 0.05


#: real streams read with a version-2.0 divisor (D14): VREng's jag (its raw head yaw is 0.56 rad, its lips
#: beyond 1000 units); VREng's eyes.fap is read as published (its lids close at about 1024, as meant)
REAL_DIVISOR = {"jag.fap": 20.0}


def real_maxima(realdata) -> dict[int, float]:
    """{fap: largest |value|} over the real streams (as published; jag with v20_divisor 20)."""
    from mpeg4fa.fap import read_fap

    out: dict[int, float] = {}
    for p in sorted(realdata.rglob("*.fap")):
        s = read_fap(p, v20_divisor=REAL_DIVISOR.get(p.name, 1.0))
        v = np.where(np.asarray(s.mask, bool), np.abs(np.asarray(s.values, np.float64)), 0.0)
        for j in np.nonzero(v.max(axis=0) > 0)[0]:
            out[int(j) + 1] = max(out.get(int(j) + 1, 0.0), float(v[:, j].max()))
    return out


def extreme_values(fap_id: int, real: dict[int, float] | None = None) -> list[float]:
    """The grid of one FAP: the sheet range or the largest real value, whichever is larger, and half of it."""
    f = spec.fap(fap_id)
    top = AU_RANGE if f.units == "AU" else JAW_RANGE if fap_id == 3 else SHEET_RANGE
    top = max(top, (real or {}).get(fap_id, 0.0))
    vals = [top / 2, top]
    return vals if f.unidirectional else vals + [-top / 2, -top]


class Quality:
    """Per-frame quality figures of the default face against its neutral pose."""

    def __init__(self, model) -> None:
        self.model = model
        self.neutral = deform(model, {})
        self.names = [m.name for m in model.meshes]
        self.faces = [np.asarray(m.faces, np.int64) for m in model.meshes]
        self.skin = self.names.index("Skin")
        V, F = self.neutral[self.skin], self.faces[self.skin]
        P = np.asarray(model.feature_points, np.float64)

        def fp(lab):
            return P[spec.feature_point(lab).fdp_index]

        segs = []
        for line in (["2.5", "2.7", "2.2", "2.6", "2.4"], ["2.5", "2.9", "2.3", "2.8", "2.4"]):
            pts = np.array([fp(lab) for lab in line])
            for a, b in zip(pts[:-1], pts[1:]):
                t = np.linspace(0.0, 1.0, 40)[:, None]
                segs.append(a + t * (b - a))
        line = np.concatenate(segs)
        from scipy.spatial import cKDTree

        d, _ = cKDTree(line).query(V)
        rim = d < RIM * model.fapu["MW0"]
        self.rim_tri = rim[F].any(axis=1)
        e1, e2 = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
        n = np.cross(e1, e2)
        area = 0.5 * np.linalg.norm(n, axis=1)
        self.ok = area > 1e-4
        u = e1 / np.maximum(np.linalg.norm(e1, axis=1), 1e-12)[:, None]
        nn = n / np.maximum(2 * area, 1e-12)[:, None]
        v = np.cross(nn, u)
        E = np.stack([np.stack([np.einsum("ij,ij->i", e1, u), np.einsum("ij,ij->i", e2, u)], -1),
                      np.stack([np.einsum("ij,ij->i", e1, v), np.einsum("ij,ij->i", e2, v)], -1)], 1)
        self.Einv = np.linalg.inv(np.where(self.ok[:, None, None], E, np.eye(2)))
        self.n0 = [np.cross(P0[Fm[:, 1]] - P0[Fm[:, 0]], P0[Fm[:, 2]] - P0[Fm[:, 0]])
                   for P0, Fm in zip(self.neutral, self.faces)]
        self.teeth = [i for i, nm in enumerate(self.names) if nm.endswith("Teeth")]
        self.sclera = [i for i, nm in enumerate(self.names) if nm.endswith("Sclera")]
        self.radius = {i: _sphere(self.neutral[i])[1] for i in self.sclera}
        self.base = np.zeros(len(V), bool)
        self.base = self._inside(self.neutral)[0]

    def _inside(self, P) -> tuple[np.ndarray, float]:
        """(n,) bool: skin vertices inside the teeth (signed distance < −0.1 mm; the slabs are open at the
        back, the sign comes from the nearest face's normal) or an eyeball (closer to its centre than its
        radius − 0.1 mm), and the depth (mm) of the worst one that is not inside at neutral."""
        import igl

        V = P[self.skin]
        hit = np.zeros(len(V), bool)
        depth = np.zeros(len(V))
        for i in self.teeth:
            T, TF = P[i], self.faces[i]
            lo, hi = T.min(axis=0) - 0.5, T.max(axis=0) + 0.5
            cand = np.nonzero(((V >= lo) & (V <= hi)).all(axis=1))[0]
            if len(cand):
                sd = igl.signed_distance(V[cand], T, TF)[0]
                hit[cand] |= sd < -0.1
                depth[cand] = np.maximum(depth[cand], -sd)
        for i in self.sclera:
            c, _ = _sphere(P[i])
            d = self.radius[i] - np.linalg.norm(V - c, axis=1)
            hit |= d > 0.1
            depth = np.maximum(depth, d)
        new = hit & ~self.base
        return hit, float(depth[new].max(initial=0.0))

    def measure(self, faps) -> dict[str, float]:
        """flips (all meshes), smallest/largest principal stretch of skin triangles outside the lip rim,
        skin vertices inside the teeth or an eyeball that are not inside at neutral (the inner lip surface
        rests up to 1.2 mm into the incisors' front in the neutral face), and how deep the worst one is (mm)."""
        P = deform(self.model, faps)
        flips = 0
        for n0, Pm, Fm in zip(self.n0, P, self.faces):
            n1 = np.cross(Pm[Fm[:, 1]] - Pm[Fm[:, 0]], Pm[Fm[:, 2]] - Pm[Fm[:, 0]])
            flips += int(np.count_nonzero((np.einsum("ij,ij->i", n0, n1) < 0)
                                          & (np.linalg.norm(n0, axis=1) > 2e-4)))
        V, F = P[self.skin], self.faces[self.skin]
        G = np.stack([V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]], -1) @ self.Einv   # (m, 3, 2)
        s = np.linalg.svd(G, compute_uv=False)                                           # (m, 2)
        keep = self.ok & ~self.rim_tri
        smin, smax = float(s[keep, 1].min()), float(s[keep, 0].max())
        hit, depth = self._inside(P)
        inside = int(np.count_nonzero(hit & ~self.base))
        return {"flips": flips, "stretch_min": smin, "stretch_max": smax, "inside": inside, "depth": depth}


def _sphere(P: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares sphere (centre (3,), radius) through the points P (n, 3)."""
    A = np.column_stack([2 * P, np.ones(len(P))])
    b = (P ** 2).sum(axis=1)
    x = np.linalg.lstsq(A, b, rcond=None)[0]
    c = x[:3]
    return c, float(np.sqrt(x[3] + c @ c))
