"""FaceDefTables compiled into arrays (D2, D3, D4, D5, D13).

Every FaceDefMesh entry becomes N−1 *targets* (one per interval j, D3) on the Coordinate of its
IndexedFaceSet; every FaceDefTransform entry becomes one *transform op* on its Transform node.  Each target
and op is driven by one or two *channels*: columns of the per-frame amplitude matrix ``A`` (T, N_CHANNELS)
built by the decoder (``mpeg4fa.animate.values``):

* column f−1 (f = 3..68): low-level FAP f's value P;
* viseme v (1..14): columns ``viseme_channel(v, slot)``, slot 0 = amplitude b when viseme_select1 = v,
  slot 1 = 63 − b when viseme_select2 = v (D5; both when v1 = v2);
* expression e (1..6): ``expression_channel(e, slot)``: i1 when select1 = e, i2 when select2 = e.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import spec
from ..errors import Diagnostic, ValidationError
from ..scene.nodes import Node

N_LOW = 68
VISEME_BASE = 68
EXPRESSION_BASE = 68 + 2 * 14
N_CHANNELS = EXPRESSION_BASE + 2 * 6


def viseme_channel(v: int, slot: int) -> int:
    return VISEME_BASE + 2 * (v - 1) + slot


def expression_channel(e: int, slot: int) -> int:
    return EXPRESSION_BASE + 2 * (e - 1) + slot


def table_channels(fap_id: int, select: int) -> list[int]:
    """The channels that drive a table with key (fap_id, select); [] for never-selected FAP 1/2 tables (D5)."""
    if fap_id == 1:
        return [viseme_channel(select, 0), viseme_channel(select, 1)] if 1 <= select <= 14 else []
    if fap_id == 2:
        return [expression_channel(select, 0), expression_channel(select, 1)] if 1 <= select <= 6 else []
    return [fap_id - 1]


def _err(node: Node, field_name: str, msg: str, source: str) -> ValidationError:
    pos = node.where(field_name)
    if pos is None:
        return ValidationError(msg, source)
    return ValidationError(msg, pos.source, pos.line, pos.col)


def table_label(fap_id: int, select: int) -> str:
    if fap_id == 1:
        return f"viseme{select:02d}_{spec.viseme(select).label}" if 0 <= select <= 14 else f"viseme{select:02d}"
    if fap_id == 2:
        return (f"expression{select:02d}_{spec.expression(select).name}" if 0 <= select <= 6
                else f"expression{select:02d}")
    return f"fap{fap_id:02d}_{spec.FAP_NAMES[fap_id]}"


@dataclass(eq=False)
class TableInfo:
    """One FaceDefTables node: index (document order), key, node, and its entries' target/op ranges."""

    index: int
    fap_id: int
    select: int
    node: Node
    channels: list[int]
    n_mesh: int = 0
    n_transform: int = 0

    @property
    def key(self) -> tuple[int, int] | int:
        return (self.fap_id, self.select) if self.fap_id in (1, 2) else self.fap_id

    @property
    def selected(self) -> bool:
        return bool(self.channels)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class CoordTargets:
    """The morph targets of one Coordinate (D3), compiled and read-only: per target (n_t,) arrays and per-target
    sparse data (built by :class:`CoordTargetsBuilder`).

    table/entry/interval/fap_id/select: (n_t,) int64; lo/hi: (n_t,) float64 the finite borders I_j, I_{j+1};
    first/last: (n_t,) bool whether j is the outer interval (extrapolated under ``beyond="extrapolate"``);
    channels: (n_t, 2) int64 the channels that drive each target (second −1 for low-level tables);
    indices[t]: (K,) int64 vertex indices; disp[t]: (K, 3) float64 raw D[k][j] (not scaled by s_f); names[t]:
    the target's name.  Every array is read-only; indices/disp/names are tuples.
    """

    table: np.ndarray
    entry: np.ndarray
    interval: np.ndarray
    fap_id: np.ndarray
    select: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    first: np.ndarray
    last: np.ndarray
    channels: np.ndarray
    indices: tuple[np.ndarray, ...]
    disp: tuple[np.ndarray, ...]
    names: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.table)


@dataclass(eq=False)
class CoordTargetsBuilder:
    """The per-target lists one Coordinate's targets are collected in while the tables compile; :meth:`build`
    makes the read-only :class:`CoordTargets`."""

    table: list[int] = field(default_factory=list)
    entry: list[int] = field(default_factory=list)
    interval: list[int] = field(default_factory=list)
    fap_id: list[int] = field(default_factory=list)
    select: list[int] = field(default_factory=list)
    lo: list[float] = field(default_factory=list)
    hi: list[float] = field(default_factory=list)
    first: list[bool] = field(default_factory=list)
    last: list[bool] = field(default_factory=list)
    channels: list[tuple[int, int]] = field(default_factory=list)
    indices: list[np.ndarray] = field(default_factory=list)
    disp: list[np.ndarray] = field(default_factory=list)
    names: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.table)

    def add(self, table: int, entry: int, interval: int, fap_id: int, select: int, lo: float, hi: float,
            first: bool, last: bool, channels: tuple[int, int], indices: np.ndarray, disp: np.ndarray,
            name: str) -> None:
        """One target: interval ``interval`` of FaceDefMesh entry ``entry`` of table ``table``."""
        for key, value in (("table", table), ("entry", entry), ("interval", interval), ("fap_id", fap_id),
                           ("select", select), ("lo", lo), ("hi", hi), ("first", first), ("last", last),
                           ("channels", channels), ("indices", indices), ("disp", disp), ("names", name)):
            getattr(self, key).append(value)

    def build(self) -> CoordTargets:
        ints = {k: _readonly(np.asarray(getattr(self, k), np.int64))
                for k in ("table", "entry", "interval", "fap_id", "select")}
        idx = tuple(_readonly(np.asarray(i, np.int64)) for i in self.indices)
        disp = tuple(_readonly(np.ascontiguousarray(d, np.float64)) for d in self.disp)
        return CoordTargets(**ints, lo=_readonly(np.asarray(self.lo, np.float64)),
                            hi=_readonly(np.asarray(self.hi, np.float64)),
                            first=_readonly(np.asarray(self.first, bool)), last=_readonly(np.asarray(self.last, bool)),
                            channels=_readonly(np.asarray(self.channels, np.int64).reshape(-1, 2)),
                            indices=idx, disp=disp, names=tuple(self.names))


@dataclass(eq=False)
class TransformOp:
    """One FaceDefTransform entry (D4) driven by one channel: kind "rotation" | "scale" | "translation"."""

    node: Node
    table: int
    entry: int
    fap_id: int
    select: int
    slot: int
    channel: int
    kind: str
    axis: np.ndarray
    angle: float
    vec: np.ndarray

    @property
    def order_key(self) -> tuple[int, int, int, int]:
        """Composition order (D4, D5, D13): fapID, then the high-level slot, then document order."""
        return (self.fap_id, self.slot, self.table, self.entry)


def _borders(fdm: Node, source: str) -> np.ndarray:
    b = np.asarray(fdm.fields.get("intervalBorders", np.zeros(0, np.int64)), dtype=np.int64).ravel()
    if b.shape[0] < 2:
        raise _err(fdm, "intervalBorders", f"intervalBorders needs at least 2 borders (found {b.shape[0]}) (D2)",
                   source)
    for i in range(1, b.shape[0]):
        if not b[i] > b[i - 1]:
            raise _err(fdm, "intervalBorders", f"intervalBorders must be strictly increasing (item {i + 1}: "
                       f"{int(b[i])} after {int(b[i - 1])}) (D2)", source)
    nz = int(np.count_nonzero(b == 0))
    if nz != 1:
        raise _err(fdm, "intervalBorders", "intervalBorders must contain exactly one 0 (found "
                   f"{'none' if nz == 0 else nz}) (D2)", source)
    return b


def compile_mesh_entry(fdm: Node, n_points: int, order: str, source: str
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check a FaceDefMesh (D2) and return borders (N,) int64, coordIndex (K,) int64 and D (K, N−1, 3)."""
    b = _borders(fdm, source)
    ci = np.asarray(fdm.fields.get("coordIndex", np.zeros(0, np.int64)), dtype=np.int64).ravel()
    seen: dict[int, int] = {}
    for i, v in enumerate(ci.tolist()):
        if not 0 <= v < n_points:
            raise _err(fdm, "coordIndex", f"coordIndex item {i + 1} = {v} is outside 0..{n_points - 1} (D2)",
                       source)
        if v in seen:
            raise _err(fdm, "coordIndex", f"coordIndex item {i + 1} repeats vertex {v} (D2)", source)
        seen[v] = i
    k, n_int = ci.shape[0], b.shape[0] - 1
    d = np.asarray(fdm.fields.get("displacements", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
    if d.shape[0] != k * n_int:
        raise _err(fdm, "displacements", f"displacements has {d.shape[0]} vectors; expected K\u00d7(N\u2212"
                   f"1) = {k}\u00d7{n_int} = {k * n_int} (D2)", source)
    if not np.all(np.isfinite(d)):
        raise _err(fdm, "displacements", "displacements holds a non-finite number (D10)", source)
    if order == "vertex":
        dk = d.reshape(k, n_int, 3)
    elif order == "interval":
        dk = d.reshape(n_int, k, 3).transpose(1, 0, 2)
    else:
        raise ValidationError(f"displacement_order must be 'vertex' or 'interval', not {order!r} (D2)")
    return b, ci, np.ascontiguousarray(dk)


def compile_transform_entry(fdt: Node, source: str) -> tuple[str, np.ndarray, float, np.ndarray]:
    """Check a FaceDefTransform (D4): (kind, unit axis (3,), angle, vector (3,) for scale/translation)."""
    fid = int(fdt.fields.get("fieldId", 1))
    kinds = {1: "rotation", 2: "scale", 3: "translation"}
    if fid not in kinds:
        raise _err(fdt, "fieldId", f"fieldId {fid} is not 1 (rotation), 2 (scale) or 3 (translation) (D4)",
                   source)
    kind = kinds[fid]
    axis = np.array([0.0, 0.0, 1.0])
    angle = 0.0
    vec = np.zeros(3)
    if kind == "rotation":
        rd = np.asarray(fdt.fields.get("rotationDef", (0.0, 0.0, 1.0, 0.0)), dtype=np.float64)
        if not np.all(np.isfinite(rd)):
            raise _err(fdt, "rotationDef", "rotationDef holds a non-finite number (D10)", source)
        n = float(np.linalg.norm(rd[:3]))
        if n == 0.0:
            raise _err(fdt, "rotationDef", "rotationDef has a zero axis (D4)", source)
        axis, angle = rd[:3] / n, float(rd[3])
    elif kind == "scale":
        vec = np.asarray(fdt.fields.get("scaleDef", (1.0, 1.0, 1.0)), dtype=np.float64)
        if not np.all(np.isfinite(vec)):
            raise _err(fdt, "scaleDef", "scaleDef holds a non-finite number (D10)", source)
    else:
        vec = np.asarray(fdt.fields.get("translationDef", (0.0, 0.0, 0.0)), dtype=np.float64)
        if not np.all(np.isfinite(vec)):
            raise _err(fdt, "translationDef", "translationDef holds a non-finite number (D10)", source)
    return kind, axis, angle, vec


def check_table_key(table: Node, source: str, diags: list[Diagnostic]) -> tuple[int, int]:
    """fapID (1..68, D10) and highLevelSelect (D5) of a FaceDefTables node."""
    fap_id = table.fields.get("fapID", 1)
    if not isinstance(fap_id, (int, np.integer)) or not 1 <= int(fap_id) <= 68:
        raise _err(table, "fapID", f"fapID {fap_id} is outside 1..68 (D10)", source)
    select = int(table.fields.get("highLevelSelect", 1))
    fap_id = int(fap_id)
    if (fap_id == 1 and not 1 <= select <= 14) or (fap_id == 2 and not 1 <= select <= 6):
        pos = table.where("highLevelSelect")
        what = "viseme" if fap_id == 1 else "expression"
        diags.append(Diagnostic(
            f"FaceDefTables fapID {fap_id} highLevelSelect {select} is never selected (no {what} {select}; D5)",
            pos.source if pos else source, pos.line if pos else None, pos.col if pos else None,
            code="D5"))
    return fap_id, select
