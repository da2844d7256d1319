"""FAPU from the FDP feature points (D1, D12)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .. import spec
from ..errors import ValidationError
from ..options import parse_fapu_text
from ..scene.nodes import Node

_AXIS = "xyz"
_MINUS = "\u2212"


def _num(x: float) -> str:
    s = f"{x:g}"
    return s.replace("-", _MINUS)


def _where(node: Node | None, field_name: str, source: str, item: int | None = None
           ) -> tuple[str, int | None, int | None]:
    """Source, line, column of a field (or of one of its items, D1: "the featurePointsCoord point of the first
    point named")."""
    if node is None:
        pos = None
    elif item is not None:
        pos = node.item_where(field_name, item)
    else:
        pos = node.where(field_name)
    if pos is None:
        return source, None, None
    return pos.source, pos.line, pos.col


def feature_points_from_fdp(fdp: Node | None, source: str) -> tuple[np.ndarray, np.ndarray, Node | None]:
    """(84, 3) float64 feature points (NaN rows where missing) and (84,) bool presence (D12).

    More than 84 points is a positioned error; a NULL featurePointsCoord counts as 0 points.
    """
    pts = np.full((spec.N_FEATURE_POINTS, 3), np.nan)
    present = np.zeros(spec.N_FEATURE_POINTS, bool)
    coord = fdp.fields.get("featurePointsCoord") if fdp is not None else None
    if coord is None:
        return pts, present, None
    if getattr(coord, "type", None) != "Coordinate":  # a scene built in code; the parser refuses it (D18)
        src, line, col = _where(fdp, "featurePointsCoord", source)
        raise ValidationError(f"FDP.featurePointsCoord needs a Coordinate node, found "
                              f"{getattr(coord, 'type', type(coord).__name__)}", src, line, col)
    raw = np.asarray(coord.fields.get("point", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
    if raw.shape[0] > spec.N_FEATURE_POINTS:
        src, line, col = _where(coord, "point", source)
        raise ValidationError(
            f"featurePointsCoord has {raw.shape[0]} points; at most {spec.N_FEATURE_POINTS} are allowed "
            f"(D12)", src, line, col)
    if not np.all(np.isfinite(raw)):
        src, line, col = _where(coord, "point", source)
        raise ValidationError("featurePointsCoord holds a non-finite number (D10)", src, line, col)
    pts[: raw.shape[0]] = raw
    present[: raw.shape[0]] = True
    return pts, present, coord


def fapu_from_points(points: np.ndarray, present: np.ndarray, coord: Node | None, source: str
                     ) -> tuple[dict[str, float], dict[str, ValidationError]]:
    """The five raw FAPU distances (D1) from (84, 3) feature points, and an error per distance that cannot be
    used (non-positive, or a missing point per D12).  Distances that cannot be computed are NaN."""
    values: dict[str, float] = {}
    errors: dict[str, ValidationError] = {}
    n_present = int(present.sum())
    missing_groups: dict[str, list[str]] = {}
    for name, (a, b, axis) in spec.FAPU_DEFINITIONS.items():
        ia, ib = spec.fdp_index(a), spec.fdp_index(b)
        miss = [lab for lab, i in ((a, ia), (b, ib)) if not present[i]]
        if miss:
            values[name] = math.nan
            missing_groups.setdefault(miss[0], []).append(name)
            continue
        d = float(points[ia, axis] - points[ib, axis])
        values[name] = d
        if not d > 0:
            ax = _AXIS[axis]
            hint = ("+x must point to the face's left" if axis == 0 else "+y must point up")
            src, line, col = _where(coord, "point", source, item=ia)
            errors[name] = ValidationError(
                f"{name} = {a}.{ax} {_MINUS} {b}.{ax} = {_num(d)} is not positive (feature points {a} "
                f"[fdp_index {ia}] and {b} [fdp_index {ib}]); {hint} (MPEG4-FBA.md §4.2)", src, line, col)
    for label, names in missing_groups.items():
        idx = spec.fdp_index(label)
        who = " and ".join(names)
        verb = "needs" if len(names) == 1 else "need"
        src, line, col = _where(coord, "point", source) if coord is not None else (source, None, None)
        err = ValidationError(
            f"{who} {verb} feature point {label} (fdp_index {idx}); featurePointsCoord has {n_present} points",
            src, line, col)
        for n in names:
            errors[n] = err
    return values, errors


def explicit_fapu(fapu: Mapping[str, float]) -> dict[str, float]:
    """Check an explicit ``fapu`` mapping (D1 option): exactly the five names, finite and > 0."""
    keys = set(fapu)
    need = set(spec.FAPU_NAMES)
    if keys != need:
        missing = sorted(need - keys)
        extra = sorted(keys - need)
        parts = []
        if missing:
            parts.append("missing " + ", ".join(missing))
        if extra:
            parts.append("unknown " + ", ".join(extra))
        raise ValidationError(f"fapu must give {', '.join(spec.FAPU_NAMES)} ({'; '.join(parts)}) (D1)")
    out = {}
    for name in spec.FAPU_NAMES:
        try:
            v = float(fapu[name])
        except (TypeError, ValueError):
            raise ValidationError(f"fapu {name} = {fapu[name]!r} is not a number (D1)") from None
        if not math.isfinite(v) or v <= 0:
            raise ValidationError(f"fapu {name} = {v:g} must be finite and > 0 (D1)")
        out[name] = v
    return out


def parse_fapu_option(text: str) -> dict[str, float]:
    """``ES0=69,IRISD0=16,ENS0=51,MNS0=30,MW0=50`` (CLI ``--fapu``, D1) → checked mapping."""
    return explicit_fapu(parse_fapu_text(text))
