"""Value checks for FAP streams (DECISIONS.md D10) shared by the .fap reader and :func:`check_values`.

Per low-level FAP f (column f-1 of the (T, 68) arrays), from ``faps.csv``:

- documented range R_f = [-B_f·QP_f, +B_f·QP_f] (bidirectional) or [0, B_f·QP_f] (unidirectional);
- bitstream limit L_f = 1860·QP_f.

``range_check="default"``: outside R_f is a warning, beyond ±L_f an error; ``"strict"``: outside R_f is an
error; ``"lenient"``: beyond L_f is a warning too.  Non-finite values and FAP 1/2 fields outside their
ranges (or not integers) are always errors (D10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import options as _options, spec
from ..errors import Diagnostic, ValidationError

RANGE_CHECKS = _options.choices("range_check")   # D10 (the table: mpeg4fa.options)

#: FAP 1 fields (D5, MPEG4-FBA.md §2.2): name, low, high.
VISEME_FIELDS: tuple[tuple[str, int, int], ...] = (
    ("viseme_select1", 0, 14), ("viseme_select2", 0, 14), ("viseme_blend", 0, 63), ("viseme_def", 0, 1),
)
#: FAP 2 fields, in file/bitstream order.
EXPRESSION_FIELDS: tuple[tuple[str, int, int], ...] = (
    ("expression_select1", 0, 6), ("expression_intensity1", 0, 63), ("expression_select2", 0, 6),
    ("expression_intensity2", 0, 63), ("init_face", 0, 1), ("expression_def", 0, 1),
)
VISEME_LO = np.array([f[1] for f in VISEME_FIELDS], np.int64)
VISEME_HI = np.array([f[2] for f in VISEME_FIELDS], np.int64)
EXPRESSION_LO = np.array([f[1] for f in EXPRESSION_FIELDS], np.int64)
EXPRESSION_HI = np.array([f[2] for f in EXPRESSION_FIELDS], np.int64)

#: Largest frame number the reader accepts (exact in float64).
MAX_FRAME = 2 ** 53
#: Largest float32 magnitude (a finite float64 beyond it would become inf).
FLOAT32_MAX = float(np.finfo(np.float32).max)

#: Legacy packed Xface FAP 1 token threshold (D14.9): v1*10000+100000 + v2*100+1000 + blend+10 >= 101010.
PACKED_FAP1_MIN = 101010


def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    qp = spec.FAP_QUANT_STEP[1:].astype(np.float64)
    hi = spec.FAP_MAX_INTRA[1:].astype(np.float64) * qp
    lo = np.where(spec.FAP_UNIDIRECTIONAL[1:], 0.0, -hi)
    lim = 1860.0 * qp
    lo[:2], hi[:2], lim[:2] = -np.inf, np.inf, np.inf
    for a in (lo, hi, lim):
        a.setflags(write=False)
    return lo, hi, lim


#: (68,) float64 per column (FAP f at column f-1): R_f low, R_f high, L_f.  Columns 0/1 (FAP 1/2) are ±inf.
RANGE_LO, RANGE_HI, LIMIT = _tables()


def fmt_num(v: float) -> str:
    """A number as a message shows it: integers without ``.0``, others as the shortest float repr."""
    v = float(v)
    if math.isfinite(v) and v.is_integer() and abs(v) < 1e16:
        return str(int(v))
    if math.isfinite(v) and abs(v) < 3e38:
        f32 = np.float32(v)
        if float(f32) == v:             # a float32 value (what a FapStream holds): its shortest text
            return str(f32)
    return repr(v)


def fap_label(fap_id: int) -> str:
    """``FAP 3 (open_jaw)``."""
    return f"FAP {fap_id} ({spec.FAP_NAMES[fap_id]})"


def units(fap_id: int) -> str:
    return spec.fap(fap_id).units


def check_range_mode(range_check: str) -> str:
    return _options.check("range_check", range_check)


def range_message(fap_id: int, value: float, range_check: str) -> tuple[str, str] | None:
    """(severity, message) for low-level FAP ``fap_id`` = ``value`` under D10, or None when it is in R_f."""
    c = fap_id - 1
    lo, hi, lim = RANGE_LO[c], RANGE_HI[c], LIMIT[c]
    u = units(fap_id)
    if abs(value) > lim:
        sev = "warning" if range_check == "lenient" else "error"
        return sev, (f"{fap_label(fap_id)} = {fmt_num(value)} {u} is beyond the bitstream limit "
                     f"±{fmt_num(lim)} (1860 × QP {spec.FAP_QUANT_STEP[fap_id]}, D10)")
    if value < lo or value > hi:
        sev = "error" if range_check == "strict" else "warning"
        return sev, (f"{fap_label(fap_id)} = {fmt_num(value)} {u} is outside its documented range "
                     f"{fmt_num(lo)}..{fmt_num(hi)}")
    return None


def range_text(fap_id: int, value: float, range_check: str) -> str:
    """The message of :func:`range_message` for a value known to be outside R_f ("" when it is not)."""
    m = range_message(fap_id, value, range_check)
    return m[1] if m is not None else ""


def classify_range(vals: np.ndarray, mask: np.ndarray, range_check: str) -> tuple[np.ndarray, np.ndarray]:
    """(error, warning) boolean masks, same shape as ``vals`` ((n, 68) float64 FAP units), for the masked
    low-level values under D10 and ``range_check``.  Columns 0/1 never flag."""
    with np.errstate(invalid="ignore"):
        outside = (vals < RANGE_LO) | (vals > RANGE_HI)
        beyond = np.abs(vals) > LIMIT
    outside &= mask
    beyond &= mask
    if range_check == "lenient":
        return np.zeros_like(outside), outside | beyond
    if range_check == "strict":
        return outside | beyond, np.zeros_like(outside)
    return beyond, outside & ~beyond


def field_message(name: str, lo: int, hi: int, value: float) -> str | None:
    """Error message for a FAP 1/2 field value, or None when it is an integer in lo..hi (D10)."""
    if not math.isfinite(value):
        return f"{name} value {fmt_num(value)} is not a finite number"
    if not float(value).is_integer():
        return f"{name} = {fmt_num(value)} is not an integer"
    if not lo <= value <= hi:
        msg = f"{name} = {fmt_num(value)} is outside {lo}..{hi}"
        if name == "viseme_select1" and value >= PACKED_FAP1_MIN:
            msg += (" (this looks like the legacy packed Xface FAP 1 token v1*10000+100000 + v2*100+1000 + "
                    "blend+10, which is not supported: write FAP 1 as 4 values; D14.9)")
        return msg
    return None


@dataclass
class _First:
    diag: Diagnostic
    count: int


class RangeWarnings:
    """Collects D10 range warnings: the first occurrence per FAP (with its position) and how many values
    in total were outside, so a stream that exceeds a range in every frame gives one warning per FAP."""

    def __init__(self, source: str) -> None:
        self.source = source
        self._first: dict[int, _First] = {}

    def add(self, fap_id: int, message: str, line: int | None, col: int | None, frame: int,
            count: int = 1) -> None:
        cur = self._first.get(fap_id)
        if cur is None:
            d = Diagnostic(message, self.source, line, col, "warning", "D10",
                           {"fap": fap_id, "frame": int(frame)})
            self._first[fap_id] = _First(d, count)
        else:
            cur.count += count

    def merge_into(self, other: RangeWarnings) -> None:
        """Add this collector's findings to ``other`` (keeping ``other``'s first occurrences) and reset."""
        for fap_id, f in self._first.items():
            cur = other._first.get(fap_id)
            if cur is None:
                other._first[fap_id] = f
            else:
                cur.count += f.count
        self._first = {}

    def flush(self) -> list[Diagnostic]:
        """The collected warnings in file order; resets the collector."""
        out = []
        for fap_id, f in self._first.items():
            d = f.diag
            d.extra["count"] = f.count
            if f.count > 1:
                d.message += f" (and {f.count - 1} more value{'s' if f.count > 2 else ''} outside it; first shown)"
            out.append(d)
        self._first = {}
        out.sort(key=lambda d: (d.line or 0, d.col or 0))
        return out


def check_values(stream, range_check: str = "default") -> list[Diagnostic]:
    """Check a FapStream made in code (e.g. lipsync output) against D6/D10.

    Raises :class:`ValidationError` for array shapes/dtypes that break the FapStream contract, fps that is
    not finite and > 0, frame numbers that are negative or do not increase strictly, non-finite values, FAP
    1/2 fields outside their ranges, values beyond L_f (default) or outside R_f (``"strict"``).  Returns the
    warnings (values outside R_f; beyond L_f under ``"lenient"``), positioned at ``stream.record_lines``
    when those are known.
    """
    check_range_mode(range_check)
    T = stream.n_frames
    src = stream.source
    shapes = {"frame_numbers": (T,), "mask": (T, 68), "values": (T, 68), "viseme": (T, 4),
              "expression": (T, 6)}
    for name, shape in shapes.items():
        a = getattr(stream, name)
        if not isinstance(a, np.ndarray) or a.shape != shape:
            got = getattr(a, "shape", type(a).__name__)
            raise ValidationError(f"FapStream.{name} has shape {got}; expected {shape}", src)
    if not (isinstance(stream.fps, (int, float, np.floating, np.integer)) and math.isfinite(stream.fps)
            and stream.fps > 0):
        raise ValidationError(f"FapStream.fps = {stream.fps!r} is not a finite number > 0", src)
    lines = stream.record_lines if stream.record_lines is not None else np.zeros(T, np.int32)

    def where(i: int) -> tuple[int | None, str]:
        ln = int(lines[i]) if i < len(lines) and lines[i] else None
        return ln, f"record {i + 1} (frame {int(stream.frame_numbers[i])})"

    fn = np.asarray(stream.frame_numbers)
    if T:
        if not np.issubdtype(fn.dtype, np.integer):
            raise ValidationError(f"FapStream.frame_numbers has dtype {fn.dtype}; expected int64", src)
        bad = np.flatnonzero(fn < 0)
        if bad.size:
            ln, w = where(int(bad[0]))
            raise ValidationError(f"{w}: frame number is negative", src, ln)
        dec = np.flatnonzero(np.diff(fn) <= 0)
        if dec.size:
            i = int(dec[0]) + 1
            ln, w = where(i)
            raise ValidationError(f"{w}: frame number does not increase (previous record has frame "
                                  f"{int(fn[i - 1])}; D6)", src, ln)
    mask = np.asarray(stream.mask, bool)
    for arr, fields, col, lo, hi in ((stream.viseme, VISEME_FIELDS, 0, VISEME_LO, VISEME_HI),
                                     (stream.expression, EXPRESSION_FIELDS, 1, EXPRESSION_LO, EXPRESSION_HI)):
        a = np.asarray(arr)
        sel = mask[:, col]
        bad = sel[:, None] & ((a < lo) | (a > hi))
        if bad.any():
            i, j = (int(x) for x in np.argwhere(bad)[0])
            ln, w = where(i)
            name, flo, fhi = fields[j]
            raise ValidationError(f"{w}: {field_message(name, flo, fhi, float(a[i, j]))}", src, ln)
    vals = np.asarray(stream.values, np.float64)
    m = mask.copy()
    m[:, :2] = False
    nonfinite = m & ~np.isfinite(vals)
    if nonfinite.any():
        i, c = (int(x) for x in np.argwhere(nonfinite)[0])
        ln, w = where(i)
        raise ValidationError(f"{w}: {fap_label(c + 1)} value {vals[i, c]!r} is not a finite number", src, ln)
    diags: list[Diagnostic] = []
    acc = RangeWarnings(src)
    err, warn = classify_range(vals, m, range_check)
    if err.any():
        i, c = (int(x) for x in np.argwhere(err)[0])
        ln, w = where(i)
        raise ValidationError(f"{w}: {range_text(c + 1, float(vals[i, c]), range_check)}", src, ln)
    for c in np.flatnonzero(warn.any(axis=0)).tolist():
        rows = np.flatnonzero(warn[:, c])
        i = int(rows[0])
        ln, w = where(i)
        acc.add(int(c) + 1, f"{w}: {range_text(int(c) + 1, float(vals[i, c]), range_check)}", ln, None,
                int(fn[i]), count=int(rows.size))
    diags.extend(acc.flush())
    return diags


#: D14 hint: a version-2.0 stream read with divisor 1 whose masked values reach at least this fraction of their
#: documented range in at least V20_SHARE of the values looks like VREng's convention (values 20× larger).
V20_FRACTION, V20_SHARE = 0.5, 0.01


def v20_hint(stream, source: str, v20_divisor: float) -> Diagnostic | None:
    """A warning naming ``--v20-divisor 20`` (D14, VREng) for a version-2.0 ``stream`` read with divisor 1
    whose values are far larger than hand-made streams' (≥ half the documented range in ≥ 1 % of them)."""
    if stream.version != "2.0" or v20_divisor != 1 or not stream.n_frames:
        return None
    m = np.asarray(stream.mask, bool).copy()
    m[:, :2] = False
    if not m.any():
        return None
    span = np.maximum(np.abs(RANGE_HI), np.abs(RANGE_LO))
    span[:2] = 1.0
    big = (np.abs(np.asarray(stream.values, np.float64)) >= V20_FRACTION * span) & m
    share = big.sum() / m.sum()
    if share < V20_SHARE:
        return None
    return Diagnostic(f"version-2.0 stream with large values ({100 * share:.1f} % of them at half their "
                      f"documented range or more): VREng writes 2.0 files 20× larger; if the face looks "
                      f"grotesque, read it with --v20-divisor 20 (v20_divisor=20, D14)", source=source, line=1,
                      col=1, code="FAP-V20")
