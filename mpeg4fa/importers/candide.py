"""CANDIDE-3 → MPEG-4 face model.

* Feature points: :data:`FP_VERTEX` maps each MPEG-4 point to the CANDIDE-3 vertex whose published
  annotation describes it (positions decide left/right: +x is the face's left, MPEG4-FBA.md §4.2);
  :data:`FP_ESTIMATE` says how each point without a vertex is estimated.  Estimated points are projected onto
  the surface, except those that lie off it by definition (7.1 top of the spine, 11.5 hair above the skull).
* Animation units become FaceDefTables (:data:`AU_TO_FAP`).  A unit moving vertex k by δ_k per unit of its
  parameter becomes a one-interval FaceDefMesh with D_k = δ_k / c, where c = δ_lead · d_f is the motion of the
  FAP's feature point along the FAP's positive direction: then FAP value P moves that point by P × FAPU_f
  (D3, table_units="fapu"), and the unit at parameter a equals the FAP at P = a · c / FAPU_f.  Symmetric units
  are split at x = 0 into the left and right FAP (vertices on the midline get half to each side); two units on
  one FAP with opposite signs (Eyes closed / Upper lid raiser) become the two intervals of one table.
* Shape units are applied to the neutral vertices before anything else (``shape={"Mouth width": 0.5}``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import spec
from ..errors import ValidationError
from ._points import Estimate, resolve_points
from ._scene import MeshPart, MeshTable, face_scene
from .wfm import Unit, Wfm, read_wfm

#: MPEG-4 feature point -> CANDIDE-3 vertex (from the CANDIDE-3 vertex annotations)
FP_VERTEX: dict[str, int] = {
    "2.1": 10, "2.2": 87, "2.3": 40, "2.4": 88, "2.5": 89, "2.6": 81, "2.7": 82, "2.8": 83, "2.9": 84,
    "2.10": 9, "2.11": 32, "2.12": 65, "2.13": 30, "2.14": 63,
    "3.1": 21, "3.2": 54, "3.3": 22, "3.4": 55, "3.7": 20, "3.8": 56, "3.9": 24, "3.10": 57, "3.11": 23,
    "3.12": 53, "3.13": 19, "3.14": 52,
    "4.1": 17, "4.2": 50, "4.3": 16, "4.4": 49, "4.5": 15, "4.6": 48,
    "5.1": 90, "5.2": 91, "5.3": 27, "5.4": 60,
    "8.1": 7, "8.2": 8, "8.3": 31, "8.4": 64, "8.5": 79, "8.6": 80, "8.7": 85, "8.8": 86, "8.9": 66, "8.10": 33,
    "9.1": 26, "9.2": 59, "9.3": 5, "9.4": 112, "9.5": 111, "9.6": 78, "9.7": 77, "9.12": 94, "9.13": 92,
    "9.14": 93, "9.15": 6,
    "10.7": 28, "10.8": 61, "10.9": 29, "10.10": 62,
    "11.2": 46, "11.3": 13, "11.4": 0,
}

#: how the points without a CANDIDE vertex are estimated: (kind, vertices or labels, offset in head heights)
FP_ESTIMATE: dict[str, Estimate] = {
    "3.5": ("mean_vertices", (67, 68, 71, 72), (0, 0, 0)),       # centre of the left iris box
    "3.6": ("mean_vertices", (69, 70, 73, 74), (0, 0, 0)),
    "6.1": ("mean_points", ("2.2", "2.3"), (0, 0, 0)),           # no tongue: at the closed mouth
    "6.2": ("mean_points", ("2.2", "2.3"), (0, 0, -0.02)),
    "6.3": ("mean_points", ("2.2", "2.4"), (0, 0, 0)),
    "6.4": ("mean_points", ("2.2", "2.5"), (0, 0, 0)),
    "7.1": ("mean_points", ("10.7", "10.8"), (0, -0.05, 0)),    # top of the spine: inside, between the ears
    "9.8": ("mean_points", ("2.2",), (0, 0, 0)),                 # no teeth: at the closed lips
    "9.9": ("mean_points", ("2.3", "2.10"), (0, 0, 0)),
    "9.10": ("mean_points", ("2.2",), (0, 0, 0)),
    "9.11": ("mean_points", ("2.3",), (0, 0, 0)),
    "10.1": ("mean_points", ("10.9",), (0, 0.03, -0.03)),        # no ears: around the ear contact points
    "10.2": ("mean_points", ("10.10",), (0, 0.03, -0.03)),
    "10.3": ("mean_points", ("10.7", "10.9"), (0, 0, -0.05)),
    "10.4": ("mean_points", ("10.8", "10.10"), (0, 0, -0.05)),
    "10.5": ("mean_points", ("10.7",), (0, -0.03, 0)),
    "10.6": ("mean_points", ("10.8",), (0, -0.03, 0)),
    "11.1": ("mean_vertices", (1, 34), (0, 0, 0)),               # middle of the hair line
    "11.5": ("mean_points", ("11.4",), (0, 0.02, 0)),            # hair thickness: above the skull
    "11.6": ("mean_points", ("11.4",), (0, -0.15, -0.1)),        # no back of the head: rear top edge
}
#: estimated points that are not projected onto the surface (they lie off it by definition)
OFF_SURFACE = ("7.1", "11.5")

#: CANDIDE-3 animation unit -> (left FAP, right FAP or None, interval side "pos"/"neg"/"auto")
AU_TO_FAP: dict[str, tuple[int, int | None]] = {
    "Jaw drop": (3, None),
    "Jaw z-push": (14, None),
    "Jaw x-push": (15, None),
    "Upper lip raiser": (51, None),
    "Lip stretcher": (53, 54),
    "Lip corner depressor": (59, 60),
    "Outer brow raiser": (35, 36),
    "Inner brows raiser": (31, 32),
    "Brow lowerer": (37, 38),      # it draws the brows together (and down): squeeze_l/r_eyebrow
    "Eyes closed": (19, 20),
    "Lid tightener": (21, 22),
    "Upper lid raiser": (19, 20),
}
#: units with no MPEG-4 low-level counterpart (kept out of the tables, listed in the report)
UNMAPPED = ("Nose wrinkler", "Lip presser")
MIDLINE = 1e-9


@dataclass
class ImportReport:
    """What an import did: per FAP the unit(s) used and the factor c, and notes (estimated points...)."""

    tables: dict[int, list[str]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    factors: dict[tuple[str, int], float] = field(default_factory=dict)


def feature_points(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(84, 3) MPEG-4 feature points on CANDIDE vertices ``V`` (FP_VERTEX / FP_ESTIMATE)."""
    return resolve_points(V, F, FP_VERTEX, FP_ESTIMATE, OFF_SURFACE)


def _direction(fap_id: int) -> np.ndarray:
    d = spec.fap(fap_id).direction
    if d is None:
        raise ValidationError(f"FAP {fap_id} is not a translation FAP")
    return np.asarray(d, float)


def _unit_side(unit: Unit, V: np.ndarray, side: int | None) -> tuple[np.ndarray, np.ndarray]:
    """The part of ``unit`` on one side (+1 left, -1 right, None all); midline vertices get half."""
    if side is None:
        return unit.indices, unit.deltas
    x = V[unit.indices, 0]
    keep = (x * side > MIDLINE) | (np.abs(x) <= MIDLINE)
    scale = np.where(np.abs(x[keep]) <= MIDLINE, 0.5, 1.0)[:, None]
    return unit.indices[keep], unit.deltas[keep] * scale


def _lead_factor(fap_id: int, idx: np.ndarray, d: np.ndarray, V: np.ndarray, pts: np.ndarray,
                 unit_name: str) -> float:
    """c = motion of the FAP's feature point (its nearest unit vertex) along the FAP's direction."""
    label = spec.fap(fap_id).fdp_point
    lead = pts[spec.fdp_index(label)]
    k = int(np.argmin(np.linalg.norm(V[idx] - lead, axis=1)))
    c = float(d[k] @ _direction(fap_id))
    if abs(c) < 1e-12:
        raise ValidationError(f"unit {unit_name!r} does not move feature point {label} along FAP {fap_id}'s "
                              f"direction; it cannot define that FAP")
    return c


def import_candide(source: str | Path | Wfm, *, shape: dict[str, float] | None = None
                   ) -> tuple["object", ImportReport]:
    """Import a CANDIDE ``.wfm`` (path or parsed): returns (Scene, report)."""
    wfm = source if isinstance(source, Wfm) else read_wfm(source)
    V = wfm.shaped(shape)
    F = wfm.faces
    pts = feature_points(V, F)
    report = ImportReport()
    report.notes.append("estimated feature points: " + " ".join(sorted(FP_ESTIMATE, key=spec.fdp_index)))
    # per FAP: {"pos": (idx, D), "neg": (idx, D)}
    halves: dict[int, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    for unit in wfm.animation_units:
        if unit.fap is not None:
            fap_id = unit.fap[0]
            if spec.fap(fap_id).direction is None:
                report.notes.append(f"unit {unit.name!r} (FAP {fap_id}) is a rotation: not imported")
                continue
            sides: list[tuple[int, int | None]] = [(fap_id, None)]
        elif unit.name in AU_TO_FAP:
            left, right = AU_TO_FAP[unit.name]
            sides = [(left, None)] if right is None else [(left, +1), (right, -1)]
        else:
            report.notes.append(f"unit {unit.name!r} has no MPEG-4 low-level FAP counterpart: not imported")
            continue
        for fap_id, side in sides:
            idx, d = _unit_side(unit, V, side)
            c = _lead_factor(fap_id, idx, d, V, pts, unit.name)
            half = "pos" if c > 0 else "neg"
            if half in halves.get(fap_id, {}):
                report.notes.append(f"unit {unit.name!r}: FAP {fap_id} already has a {half} interval; skipped")
                continue
            halves.setdefault(fap_id, {})[half] = (idx, d / c)
            report.tables.setdefault(fap_id, []).append(unit.name)
            report.factors[(unit.name, fap_id)] = c
    tables = []
    for fap_id in sorted(halves):
        f = spec.fap(fap_id)
        bound = int(f.documented_range[1])       # B·QP (D10)
        h = halves[fap_id]
        borders = ([-bound] if "neg" in h else []) + [0] + ([bound] if "pos" in h else [])
        idx = np.unique(np.concatenate([h[k][0] for k in h]))
        disp = np.zeros((len(idx), len(borders) - 1, 3))
        for j, key in enumerate(k for k in ("neg", "pos") if k in h):
            ui, ud = h[key]
            np.add.at(disp[:, j], np.searchsorted(idx, ui), ud)
        tables.append(MeshTable(fap_id, 1, [(0, np.asarray(borders), idx, disp)]))
    part = MeshPart("Candide", V, F, (0.85, 0.68, 0.58), wfm.texcoords)
    info = [f"imported from {Path(str(wfm.source)).name} by mpeg4fa (CANDIDE-3)"]
    scene = face_scene([part], pts, tables, source=str(wfm.source), info=info)
    return scene, report


def unit_equivalent_fap(report: ImportReport, unit: str, fap_id: int, value: float, fapu: float) -> float:
    """The FAP value that reproduces ``unit`` at parameter ``value``: P = a · c / FAPU_f."""
    return value * report.factors[(unit, fap_id)] / fapu
