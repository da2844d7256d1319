"""Motion checks: decode each FAP at its extremes and look at what its feature point does (MOT001..MOT007).

The check amplitude of FAP f is ``min(CHECK_AMPLITUDE[unit], documented bound)`` FAP units, in both signs
for bidirectional FAPs (the documented ranges of MPEG4-FBA.md §2.1 are bitstream alphabet bounds, far beyond
natural motion: FAP 3 would drop the jaw by 4.2 MNS0).  Eyelid closure (MOT004) is checked at 1024 IRISD,
where the upper-lid point must reach the lower one (FAP 19 = 1024 moves 3.1 by one IRISD0).
"""

from __future__ import annotations

import numpy as np

from .. import spec
from .findings import Collector

#: check amplitude per unit, in FAP units (half a FAPU distance for lengths; 0.2 rad for angles)
CHECK_AMPLITUDE = {"IRISD": 512.0, "ES": 256.0, "ENS": 256.0, "MNS": 512.0, "MW": 256.0, "AU": 20000.0}
#: the feature point moved by an amount between these multiples of P × FAPU passes MOT002
SCALE_BOUNDS = (0.2, 5.0)
#: lip pairs (upper, lower) that must not cross (MOT006)
LIP_PAIRS = (("2.2", "2.3"), ("2.6", "2.8"), ("2.7", "2.9"), ("8.1", "8.2"), ("8.5", "8.7"), ("8.6", "8.8"))
LIP_FAPS = (4, 5, 8, 9, 10, 11, 51, 52, 55, 56, 57, 58)
#: (FAP, feature point whose motion shows the rotation, axis index, expected sign at positive P)
ROTATION_PROBES = {23: ("3.5", 0, +1), 24: ("3.6", 0, +1), 25: ("3.5", 1, -1), 26: ("3.6", 1, -1),
                   48: ("9.3", 1, -1), 49: ("9.3", 0, +1), 50: ("11.1", 0, -1)}


def check_amplitude(fap_id: int) -> float:
    f = spec.fap(fap_id)
    return min(CHECK_AMPLITUDE[f.units], f.documented_range[1])


class _Probe:
    """Neutral geometry of a model, flattened over mesh instances, with nearest-vertex lookup."""

    def __init__(self, model) -> None:
        self.model = model
        neutral = model.neutral_points()
        self.sizes = [len(p) for p in neutral]
        self.offsets = np.cumsum([0] + self.sizes)
        self.neutral = np.concatenate(neutral) if neutral else np.zeros((0, 3))
        fp = model.feature_points
        self.lead: dict[str, int] = {}
        have = [p for p in spec.feature_points() if model.fp_present[p.fdp_index]] if len(self.neutral) else []
        if have:
            # the nearest vertex of each feature point (exact distances; no k-d tree to build or import for ~80
            # queries)
            for p in have:
                d = self.neutral - fp[p.fdp_index]
                self.lead[p.label] = int(np.argmin(np.einsum("ij,ij->i", d, d)))
        self.faces = [m.faces.astype(np.int64) + self.offsets[i] for i, m in enumerate(model.meshes)]
        self.scale = float(np.ptp(self.neutral, axis=0).max()) if len(self.neutral) else 1.0
        # per mesh: the neutral face normals and their lengths (every FAP's MOT005 compares against them), float32
        # like the decoded points they are compared with
        self.normals0 = [_tri_normals(self.neutral, f).astype(np.float32) for f in self.faces]
        self.areas0 = [np.sqrt(np.einsum("ij,ij->i", n, n)) for n in self.normals0]
        self.last32 = self.neutral.astype(np.float32)       # the float32 points of the last deform

    def deform(self, values: dict) -> np.ndarray:
        """(N, 3) float64 Face-frame points of all mesh instances for one frame (float32 in ``last32``)."""
        out = self.model.deform(values)
        if not out:
            return self.neutral
        self.last32 = np.concatenate(out).astype(np.float32, copy=False)
        return self.last32.astype(np.float64)


def _tri_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) unnormalised normals (e1 × e2) of the triangles ``faces`` (F, 3) of ``points`` (N, 3)."""
    p0 = points[faces[:, 0]]
    e1 = points[faces[:, 1]] - p0
    e2 = points[faces[:, 2]] - p0
    out = np.empty_like(e1)
    out[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    out[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    out[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return out


def check_motion(model, col: Collector) -> None:
    """MOT001..MOT007 for every low-level FAP that has a table."""
    if not model.meshes:
        return
    probe = _Probe(model)
    units = model.fap_units
    fdp_where = model.fdp.where("faceDefTables") if model.fdp is not None else None
    table_pos: dict = {}
    for t in model.tables:
        table_pos.setdefault(t.fap_id, getattr(t, "node", None))
    moved_at: dict[tuple[int, float], np.ndarray] = {}

    def where(fap_id):
        node = table_pos.get(fap_id)
        return (node.pos if node is not None and node.pos is not None else fdp_where)

    for f in spec.faps()[2:]:
        if not model.has_table(f.id) or not np.isfinite(units[f.id]):
            continue
        amp = check_amplitude(f.id)
        signs = (1.0,) if f.unidirectional else (1.0, -1.0)
        for sign in signs:
            pts = probe.deform({f.id: sign * amp})
            moved_at[(f.id, sign)] = pts
            delta = pts - probe.neutral
            _check_direction(f, sign, amp, units[f.id], delta, probe, col, where(f.id))
            _check_faces(f, sign, amp, pts, delta, probe, col, where(f.id))
            if f.id in LIP_FAPS:
                _check_lips(f, sign, amp, pts, probe, model, col, where(f.id))
    _check_mirrors(model, moved_at, probe, col, where)
    _check_eyelids(model, probe, col, where)


def _check_direction(f, sign, amp, unit, delta, probe, col, pos) -> None:
    label = f.fdp_point
    if f.id in ROTATION_PROBES:
        label, axis, expect = ROTATION_PROBES[f.id]
        d = np.zeros(3)
        d[axis] = expect
    elif f.direction is not None:
        d = np.asarray(f.direction)
    else:
        d = None
    if label not in probe.lead:
        return
    v = probe.lead[label]
    move = delta[v]
    if np.linalg.norm(move) <= 1e-9 * probe.scale:
        if sign > 0:
            col.add("MOT007", f"FAP {f.id} ({f.name}) at {sign * amp:g} does not move the vertex at feature point "
                    f"{label}", pos, hint="the table's coordIndex should include the feature point's vertex")
        return
    if d is None:
        return
    along = float(move @ d) * sign
    if along <= 0:
        col.add("MOT001", f"FAP {f.id} ({f.name}) = {sign * amp:g} moves feature point {label} "
                f"{'against' if along < 0 else 'across'} its documented direction ({f.positive_motion} for positive "
                f"values): motion {np.round(move, 4).tolist()}", pos)
        return
    if f.units != "AU":
        expected = amp * unit
        ratio = along / expected
        lo, hi = SCALE_BOUNDS
        if not lo <= ratio <= hi:
            col.add("MOT002", f"FAP {f.id} ({f.name}) = {sign * amp:g} {f.units} moves feature point {label} by "
                    f"{along:.4g}, {ratio:.2f} × the expected P × {f.units} = {expected:.4g}", pos,
                    hint="displacements are per FAP unit; the FAPU scales them (D3, table_units)")


def _check_faces(f, sign, amp, pts, delta, probe, col, pos) -> None:
    eps = 1e-9 * probe.scale
    moved = np.einsum("ij,ij->i", delta, delta) > eps * eps
    flipped = degenerate = 0
    for i, (faces, n0_all, a0_all) in enumerate(zip(probe.faces, probe.normals0, probe.areas0)):
        part = moved[probe.offsets[i]:probe.offsets[i + 1]]
        if not part.any():
            continue
        if part.all():                      # the whole mesh moved (a head rotation): every face, no mask
            fc, n0, a0 = faces, n0_all, a0_all
        else:
            touched = moved[faces].any(axis=1)
            fc = faces[touched]
            n0, a0 = n0_all[touched], a0_all[touched]
        n1 = _tri_normals(probe.last32, fc)
        a1 = np.sqrt(np.einsum("ij,ij->i", n1, n1))
        good = a0 > 0
        flipped += int(np.count_nonzero((np.einsum("ij,ij->i", n0, n1) < 0) & good))
        degenerate += int(np.count_nonzero((a1 < 1e-4 * a0) & good))
    if flipped or degenerate:
        col.add("MOT005", f"FAP {f.id} ({f.name}) = {sign * amp:g}: {flipped} triangles flip and {degenerate} "
                "become degenerate", pos)


def _check_lips(f, sign, amp, pts, probe, model, col, pos) -> None:
    tol = 0.02 * model.fapu.get("MNS0", probe.scale)
    for up, low in LIP_PAIRS:
        if up in probe.lead and low in probe.lead:
            gap = pts[probe.lead[up], 1] - pts[probe.lead[low], 1]
            neutral_gap = probe.neutral[probe.lead[up], 1] - probe.neutral[probe.lead[low], 1]
            if gap < -tol and neutral_gap >= -tol:
                col.add("MOT006", f"FAP {f.id} ({f.name}) = {sign * amp:g}: lip point {up} ends {-gap:.4g} below "
                        f"{low} (the lips cross)", pos)
                return


def _check_mirrors(model, moved_at, probe, col, where) -> None:
    for a, b in spec.LR_PAIRS:
        fa, fb = spec.fap(a), spec.fap(b)
        if (a, 1.0) not in moved_at or (b, 1.0) not in moved_at:
            continue
        la, lb = fa.fdp_point, fb.fdp_point
        if la not in probe.lead or lb not in probe.lead:
            continue
        da = moved_at[(a, 1.0)][probe.lead[la]] - probe.neutral[probe.lead[la]]
        db = moved_at[(b, 1.0)][probe.lead[lb]] - probe.neutral[probe.lead[lb]]
        expect = da if (a, b) == (23, 24) else da * np.array([-1.0, 1.0, 1.0])  # D7: 23/24 give parallel gaze
        size = max(np.linalg.norm(da), np.linalg.norm(db))
        if size > 0 and np.linalg.norm(db - expect) > 0.25 * size:
            col.add("MOT003", f"FAPs {a} and {b} ({fa.name}/{fb.name}) = {check_amplitude(a):g} do not move {la} and "
                    f"{lb} mirror-wise: {np.round(da, 4).tolist()} vs {np.round(db, 4).tolist()}", where(b))


def _sphere_fit(P: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares sphere through points P (n, 3): centre, radius, RMS radial residual."""
    A = np.hstack([2 * P, np.ones((len(P), 1))])
    b = (P * P).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:3]
    r = float(np.sqrt(max(sol[3] + c @ c, 0.0)))
    res = float(np.sqrt(np.mean((np.linalg.norm(P - c, axis=1) - r) ** 2)))
    return c, r, res


def _eyeball(model, probe, yaw_fap: int, pupil: str):
    """(centre, radius, mask of the eye's vertices) of the eyeball: the largest mesh under the Transform the
    eyeball-yaw FAP (23 left, 24 right) rotates, or else the mesh nearest the pupil; it must be a sphere
    (radial RMS residual under 5 %).  None when the model has no such part."""
    targets = {id(op.node) for op in model.ops if op.fap_id == yaw_fap}
    tr = {i for i, t in enumerate(model.transforms) if id(t.node) in targets}
    cands = [k for k, m in enumerate(model.meshes) if tr & set(m.chain)]
    if not cands and pupil in probe.lead:
        v = probe.lead[pupil]
        cands = [int(np.searchsorted(probe.offsets, v, side="right") - 1)]
    if not cands:
        return None
    k = max(cands, key=lambda i: probe.sizes[i])
    P = probe.neutral[probe.offsets[k]:probe.offsets[k + 1]]
    if len(P) < 20:
        return None
    centre, radius, res = _sphere_fit(P)
    if res > 0.05 * radius:
        return None
    own = np.zeros(len(probe.neutral), bool)
    for i in cands:
        own[probe.offsets[i]:probe.offsets[i + 1]] = True
    return centre, radius, own


def _check_eyelids(model, probe, col, where) -> None:
    irisd = model.fapu.get("IRISD0")
    if not irisd or not np.isfinite(irisd):
        return
    for fap_id, top, bottom, pupil in ((19, "3.1", "3.3", "3.5"), (20, "3.2", "3.4", "3.6")):
        if not model.has_table(fap_id) or top not in probe.lead or bottom not in probe.lead:
            continue
        pts = probe.deform({fap_id: 1024.0})
        gap = float(np.linalg.norm(pts[probe.lead[top]] - probe.neutral[probe.lead[bottom]]))
        if gap > 0.25 * irisd:
            col.add("MOT004", f"FAP {fap_id} = 1024 leaves feature point {top} {gap:.4g} from {bottom} "
                    f"({gap / irisd:.2f} IRISD0): the eyelid does not close", where(fap_id))
        eye = _eyeball(model, probe, fap_id + 4, pupil)
        if eye is None:
            continue
        centre, radius, own = eye
        others = ~own
        d0 = np.linalg.norm(probe.neutral - centre, axis=1)
        d1 = np.linalg.norm(pts - centre, axis=1)
        inside = others & (d0 >= 0.98 * radius) & (d1 < 0.98 * radius)
        n_in = int(np.count_nonzero(inside))
        if n_in:
            col.add("MOT004", f"FAP {fap_id} = 1024 pushes {n_in} vertices inside the eyeball "
                    f"(radius {radius:.4g} about {np.round(centre, 3).tolist()})", where(fap_id))


#: feature points off the skin by definition (7.1 top of the spine, 11.5 hair thickness above the skull) are
#: not surface-checked
INTERIOR_POINTS = ("7.1", "11.5")
#: FDP005 tolerance as a fraction of ES0
SURFACE_TOLERANCE = 0.05


def check_surface(model, col: Collector) -> None:
    """FDP005: each feature point lies on or near the surface of some mesh (distance ≤ 0.05 × ES0)."""
    if not model.meshes:
        return
    import igl

    es = model.fapu.get("ES0")
    neutral = model.neutral_points()
    V = np.concatenate(neutral)
    offs = np.cumsum([0] + [len(p) for p in neutral])
    F = np.concatenate([m.faces.astype(np.int64) + offs[i] for i, m in enumerate(model.meshes)])
    if not len(F):
        return
    tol = SURFACE_TOLERANCE * (es if es and np.isfinite(es) and es > 0 else float(np.ptp(V, axis=0).max()))
    idx = [p.fdp_index for p in spec.feature_points() if model.fp_present[p.fdp_index]
           and p.label not in INTERIOR_POINTS]
    if not idx:
        return
    P = np.ascontiguousarray(model.feature_points[idx], dtype=np.float64)
    d2, _, _ = igl.point_mesh_squared_distance(P, np.ascontiguousarray(V, np.float64),
                                               np.ascontiguousarray(F, np.int64))
    fpc = model.fdp.get("featurePointsCoord") if model.fdp is not None else None
    where = fpc.where("point") if fpc is not None else None
    for i, d in zip(idx, np.sqrt(d2)):
        if d > tol:
            label = spec.FEATURE_POINT_LABELS[i]
            col.add("FDP005", f"feature point {label} (fdp_index {i}) is {d:.4g} from the nearest mesh surface "
                    f"(tolerance {tol:.4g} = {SURFACE_TOLERANCE} x ES0)", where)
