"""The standard's tables as package data: 68 FAPs, 84 feature points, 15 visemes, 7 expressions, 10 FAP groups
and the FAPUs (MPEG4-FBA.md §1–§4; CSVs in ``mpeg4fa/spec/data``).

Typed access::

    >>> from mpeg4fa import spec
    >>> spec.fap(3).name
    'open_jaw'
    >>> spec.feature_point("3.1").fdp_index
    14

Vectorised arrays (index = FAP number, entry 0 unused): ``FAP_QUANT_STEP``, ``FAP_MAX_INTRA``,
``FAP_UNIDIRECTIONAL``, ``FAP_UNIT_INDEX`` (index into ``UNIT_NAMES``), ``FAP_GROUP``.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from ..errors import ValidationError

N_FAPS = 68
N_FEATURE_POINTS = 84
N_VISEMES = 15          # 0 (sil) .. 14
N_EXPRESSIONS = 7       # 0 (neutral) .. 6

#: The five length FAPU distance names (raw distances, D1) in a fixed order.
FAPU_NAMES: tuple[str, ...] = ("IRISD0", "ES0", "ENS0", "MNS0", "MW0")
#: Unit names used in the ``units`` column; ``na`` is FAP 1/2 (unit 1, D5), ``AU`` = 1e-5 rad.
UNIT_NAMES: tuple[str, ...] = ("IRISD", "ES", "ENS", "MNS", "MW", "AU", "na")
AU = 1e-5  # radians per angle unit (MPEG4-FBA.md §1)

#: FAPU distance definitions (D1): name -> (point a, point b, axis); distance = a.axis - b.axis.
FAPU_DEFINITIONS: dict[str, tuple[str, str, int]] = {
    "IRISD0": ("3.1", "3.3", 1),
    "ES0": ("3.5", "3.6", 0),
    "ENS0": ("3.5", "9.15", 1),
    "MNS0": ("9.15", "2.2", 1),
    "MW0": ("8.3", "8.4", 0),
}

_DIRECTION_VECTORS = {
    "up": (0.0, 1.0, 0.0), "down": (0.0, -1.0, 0.0), "left": (1.0, 0.0, 0.0),
    "right": (-1.0, 0.0, 0.0), "forward": (0.0, 0.0, 1.0),
}


@dataclass(frozen=True)
class Fap:
    """One row of ``faps.csv``.

    ``units``: IRISD/ES/ENS/MNS/MW/AU or ``na`` (FAP 1/2). ``quant_step`` QP_f, ``max_intra`` B_f (D10).
    ``fdp_point`` is the feature point label or ``""``.
    """

    id: int
    name: str
    description: str
    units: str
    unidirectional: bool
    positive_motion: str
    group: int
    fdp_point: str
    quant_step: int
    min_intra: int | None
    max_intra: int | None
    min_inter: int | None
    max_inter: int | None
    bifs_name: str

    @property
    def is_high_level(self) -> bool:
        return self.id in (1, 2)

    @property
    def is_angle(self) -> bool:
        return self.units == "AU"

    @property
    def documented_range(self) -> tuple[float, float]:
        """R_f of D10 in FAP units: [-B·QP, B·QP], or [0, B·QP] for unidirectional FAPs."""
        if self.max_intra is None:
            raise ValueError(f"FAP {self.id} ({self.name}) has no numeric range")
        hi = float(self.max_intra * self.quant_step)
        return (0.0 if self.unidirectional else -hi, hi)

    @property
    def bitstream_limit(self) -> float:
        """L_f = 1860 × QP_f (D10)."""
        return 1860.0 * self.quant_step

    @property
    def direction(self) -> tuple[float, float, float] | None:
        """Unit vector of the positive translation (+x = face's left, +y up, +z forward, §4.2), or None for
        rotations and other non-translation FAPs."""
        return _DIRECTION_VECTORS.get(self.positive_motion) if not self.is_angle else None


@dataclass(frozen=True)
class FeaturePoint:
    """One row of ``feature_points.csv``; ``fdp_index`` is the position in FDP.featurePointsCoord (D12)."""

    fdp_index: int
    label: str
    group: int
    description: str
    recommended_location: str
    mirror: str
    used_by_faps: tuple[int, ...]
    used_by_fapu: tuple[str, ...]
    src: str


@dataclass(frozen=True)
class Viseme:
    number: int
    phonemes: tuple[str, ...]
    example: str
    label: str
    note: str


@dataclass(frozen=True)
class Expression:
    number: int
    name: str
    description: str
    xface_alias: str


@dataclass(frozen=True)
class FapGroup:
    number: int
    name: str
    fap_ids: tuple[int, ...]


def _rows(name: str) -> list[dict[str, str]]:
    text = resources.files(__package__).joinpath("data", name).read_text(encoding="utf-8")
    return list(csv.DictReader(io.StringIO(text)))


def _int_or_none(s: str) -> int | None:
    return int(s) if s.strip() else None


@lru_cache(maxsize=1)
def faps() -> tuple[Fap, ...]:
    """All 68 FAPs, index i = FAP i+1."""
    out = []
    for r in _rows("faps.csv"):
        out.append(Fap(
            id=int(r["fap_id"]), name=r["name"], description=r["description"], units=r["units"],
            unidirectional=r["unidirectional"] == "U", positive_motion=r["positive_motion"],
            group=int(r["group"]), fdp_point=r["fdp_point"], quant_step=int(r["quant_step"]),
            min_intra=_int_or_none(r["min_intra"]), max_intra=_int_or_none(r["max_intra"]),
            min_inter=_int_or_none(r["min_inter"]), max_inter=_int_or_none(r["max_inter"]),
            bifs_name=r["bifs_name"],
        ))
    return tuple(out)


@lru_cache(maxsize=1)
def feature_points() -> tuple[FeaturePoint, ...]:
    """All 84 feature points in FDP order (fdp_index 0..83)."""
    out = []
    for r in _rows("feature_points.csv"):
        out.append(FeaturePoint(
            fdp_index=int(r["fdp_index"]), label=r["label"], group=int(r["group"]),
            description=r["description"], recommended_location=r["recommended_location"],
            mirror=r["mirror"], used_by_faps=tuple(int(x) for x in r["used_by_faps"].split()),
            used_by_fapu=tuple(r["used_by_fapu"].split()), src=r["src"],
        ))
    return tuple(out)


@lru_cache(maxsize=1)
def visemes() -> tuple[Viseme, ...]:
    """The 15 visemes, 0 (sil) .. 14 (ou)."""
    return tuple(Viseme(int(r["number"]), tuple(r["phonemes"].split()), r["example"], r["label"], r["note"])
                 for r in _rows("visemes.csv"))


@lru_cache(maxsize=1)
def expressions() -> tuple[Expression, ...]:
    """The 7 expression numbers, 0 (neutral) .. 6 (surprise)."""
    return tuple(Expression(int(r["number"]), r["name"], r["description"], r["xface_alias"])
                 for r in _rows("expressions.csv"))


@lru_cache(maxsize=1)
def fap_groups() -> tuple[FapGroup, ...]:
    """The 10 FAP groups."""
    return tuple(FapGroup(int(r["group"]), r["name"],
                          tuple(range(int(r["first_fap"]), int(r["last_fap"]) + 1)))
                 for r in _rows("fap_groups.csv"))


@lru_cache(maxsize=1)
def _fap_by_name() -> dict[str, Fap]:
    return {f.name: f for f in faps()}


@lru_cache(maxsize=1)
def _fp_by_label() -> dict[str, FeaturePoint]:
    return {p.label: p for p in feature_points()}


def fap(key: int | str) -> Fap:
    """A FAP by number (1..68) or 14496-2 name; ``ValidationError`` otherwise (D10)."""
    if isinstance(key, str):
        if key.strip().isdigit():
            key = int(key)
        else:
            try:
                return _fap_by_name()[key]
            except KeyError:
                raise ValidationError(f"unknown FAP name {key!r}") from None
    if isinstance(key, (bool, np.bool_)) or not isinstance(key, (int, np.integer)) or not 1 <= key <= N_FAPS:
        raise ValidationError(f"FAP number {key!r} is outside 1..68")
    return faps()[int(key) - 1]


def feature_point(key: str | int) -> FeaturePoint:
    """A feature point by label (``"3.1"``) or fdp_index (0..83)."""
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        if 0 <= key < N_FEATURE_POINTS:
            return feature_points()[int(key)]
        raise ValidationError(f"fdp_index {key} is outside 0..83")
    try:
        return _fp_by_label()[str(key)]
    except KeyError:
        raise ValidationError(f"unknown feature point {key!r} (labels are group.index, 2.1 .. 11.6)") from None


def fdp_index(label: str) -> int:
    """Position of feature point ``label`` in featurePointsCoord (D12)."""
    return feature_point(label).fdp_index


def viseme(number: int) -> Viseme:
    if not 0 <= number < N_VISEMES:
        raise ValidationError(f"viseme {number} is outside 0..14")
    return visemes()[number]


def expression(number: int) -> Expression:
    if not 0 <= number < N_EXPRESSIONS:
        raise ValidationError(f"expression {number} is outside 0..6")
    return expressions()[number]


def fap_group(number: int) -> FapGroup:
    if not 1 <= number <= 10:
        raise ValidationError(f"FAP group {number} is outside 1..10")
    return fap_groups()[number - 1]


def _array(fn, dtype, fill=0) -> np.ndarray:
    a = np.full(N_FAPS + 1, fill, dtype=dtype)
    for f in faps():
        a[f.id] = fn(f)
    a.setflags(write=False)
    return a


#: (69,) arrays indexed by FAP number (0 unused).
FAP_QUANT_STEP = _array(lambda f: f.quant_step, np.int64)
FAP_MAX_INTRA = _array(lambda f: f.max_intra or 0, np.int64)
FAP_UNIDIRECTIONAL = _array(lambda f: f.unidirectional, bool, False)
FAP_GROUP = _array(lambda f: f.group, np.int64)
FAP_UNIT_INDEX = _array(lambda f: UNIT_NAMES.index(f.units), np.int64, UNIT_NAMES.index("na"))
FAP_NAMES: tuple[str, ...] = ("",) + tuple(f.name for f in faps())
FEATURE_POINT_LABELS: tuple[str, ...] = tuple(p.label for p in feature_points())

#: Left/right FAP pairs (D7) and inner/outer lip pairs (inner first).
LR_PAIRS: tuple[tuple[int, int], ...] = (
    (6, 7), (8, 9), (10, 11), (12, 13), (19, 20), (21, 22), (23, 24), (25, 26), (27, 28), (29, 30),
    (31, 32), (33, 34), (35, 36), (37, 38), (39, 40), (41, 42), (53, 54), (55, 56), (57, 58), (59, 60),
    (61, 62), (65, 66), (67, 68),
)
IO_PAIRS: tuple[tuple[int, int], ...] = (
    (4, 51), (5, 52), (6, 53), (7, 54), (8, 55), (9, 56), (10, 57), (11, 58), (12, 59), (13, 60),
)


def fap_unit_values(fapu_raw: dict[str, float]) -> np.ndarray:
    """(69,) float64: FAPU_f for each FAP number given the five raw distances (D1): distance/1024 for the
    length units, AU = 1e-5 for angles, 1 for FAP 1/2 (D5)."""
    per_unit = {
        "IRISD": fapu_raw["IRISD0"] / 1024.0, "ES": fapu_raw["ES0"] / 1024.0,
        "ENS": fapu_raw["ENS0"] / 1024.0, "MNS": fapu_raw["MNS0"] / 1024.0, "MW": fapu_raw["MW0"] / 1024.0,
        "AU": AU, "na": 1.0,
    }
    out = np.ones(N_FAPS + 1)
    for f in faps():
        out[f.id] = per_unit[f.units]
    return out


__all__ = [
    "N_FAPS", "N_FEATURE_POINTS", "N_VISEMES", "N_EXPRESSIONS", "FAPU_NAMES", "UNIT_NAMES", "AU",
    "FAPU_DEFINITIONS", "Fap", "FeaturePoint", "Viseme", "Expression", "FapGroup", "faps", "feature_points",
    "visemes", "expressions", "fap_groups", "fap", "feature_point", "fdp_index", "viseme", "expression",
    "fap_group", "FAP_QUANT_STEP", "FAP_MAX_INTRA", "FAP_UNIDIRECTIONAL", "FAP_GROUP", "FAP_UNIT_INDEX",
    "FAP_NAMES", "FEATURE_POINT_LABELS", "LR_PAIRS", "IO_PAIRS", "fap_unit_values",
]
