"""Canonical .fap writer (DECISIONS.md D14.11): version 2.1, the name as given (``mpeg4fa`` if empty), fps,
the number of records, 68-token masks, LF line ends, FAP 1 always as 4 values; integral values as integers,
others as the shortest decimal that reads back to the same float32, so ``parse_fap(format_fap(s)) == s``.
"""

from __future__ import annotations

import math
import os

import numpy as np


from .._io import atomic_open
from ..errors import ValidationError
from ._records import TOKEN_RE
from .checks import MAX_FRAME, check_values
from .stream import FapStream


def format_float32(v: float) -> str:
    """Shortest decimal text that the reader turns back into the float32 ``v`` (float() then float32)."""
    f = np.float32(v)
    if f == 0 and np.signbit(f):
        return "-0"                     # preserved: the reader gives -0.0 back (issue #29)
    if f == np.floor(f) and abs(float(f)) < 2.0 ** 63:
        return str(int(f))
    # numpy's Dragon4 with unique=True gives the shortest digits that identify the float32; write them
    # positionally or with a compact exponent, whichever is shorter.
    pos = np.format_float_positional(f, unique=True, trim="-")
    mant, _, exp = np.format_float_scientific(f, unique=True, trim="-").partition("e")
    sci = f"{mant}e{int(exp)}"
    s = pos if len(pos) <= len(sci) else sci
    if np.float32(float(s)) != f:       # double rounding through float64 (never seen; be exact anyway)
        s = repr(float(f))              # the float64 value of f: exact, so float32(float(s)) == f
    return s


def format_fps(fps: float) -> str:
    fps = float(fps)
    return str(int(fps)) if fps.is_integer() and abs(fps) < 1e16 else repr(fps)


def _name(name: str) -> str:
    if "\n" in name or "\r" in name:
        raise ValidationError(f"stream name {name!r} contains a line break; it cannot be a .fap header name")
    # D14.3: header tokens are separated by spaces and tabs only (a no-break space stays inside a token)
    return " ".join(TOKEN_RE.findall(name)) or "mpeg4fa"


def _format_block(vals: np.ndarray) -> list[str]:
    """(n, k) float32 -> n strings of k space-separated numbers (integers fast, others per value)."""
    if vals.shape[1] == 0:
        return [""] * vals.shape[0]
    v = vals.astype(np.float64)
    integral = (v == np.floor(v)) & (np.abs(v) < 2.0 ** 53)
    if integral.all() and not np.signbit(v[v == 0]).any():     # -0 goes the per-value way ("-0")
        iv = v.astype(np.int64).tolist()
        return [" ".join(map(str, row)) for row in iv]
    cache: dict[float, str] = {}
    rows = []
    for row in vals.tolist():
        parts = []
        for x in row:
            s = cache.get(x)
            if s is None:
                s = cache[x] = format_float32(x)
            parts.append(s)
        rows.append(" ".join(parts))
    return rows


def _single_mask_integers(m: np.ndarray, frames: np.ndarray, vis: np.ndarray, exp: np.ndarray,
                          vals: np.ndarray) -> str | None:
    """All records of a stream with one mask and integral values, formatted by one ``%`` operation (the
    common case of files converted from Xface or VREng); None when the values are not all integral."""
    cols = np.flatnonzero(m[2:]) + 2
    v = vals[:, cols].astype(np.float64)
    if not ((v == np.floor(v)) & (np.abs(v) < 2.0 ** 53)).all() or np.signbit(v[v == 0]).any():
        return None                     # -0 is written "-0" by the per-value path
    parts = [frames[:, None]] + ([vis] if m[0] else []) + ([exp] if m[1] else []) + [v.astype(np.int64)]
    table = np.concatenate(parts, axis=1)
    mline = " ".join("1" if x else "0" for x in m)
    record = mline + "\n" + " ".join(["%d"] * table.shape[1]) + "\n"
    return (record * table.shape[0]) % tuple(table.ravel().tolist())


def format_fap(stream: FapStream) -> str:
    """The canonical .fap text of ``stream`` (D14.11).  The stream is checked first (:func:`check_values`
    with ``range_check="lenient"``: non-finite values, FAP 1/2 fields out of range and frame numbers that do
    not increase are refused; out-of-range low-level values are written as they are)."""
    check_values(stream, "lenient")
    T = stream.n_frames
    frames = np.asarray(stream.frame_numbers, np.int64)
    if T and int(frames.max()) >= MAX_FRAME:
        raise ValidationError(f"frame number {int(frames.max())} is too large for a .fap file (limit 2**53)")
    mask = np.asarray(stream.mask, bool)
    fps = float(stream.fps)
    if not math.isfinite(fps) or fps <= 0:
        raise ValidationError(f"fps {stream.fps!r} is not a finite number > 0")
    out = [f"2.1 {_name(stream.name)} {format_fps(fps)} {T}\n"]
    if T == 0:
        return out[0]
    vis = np.asarray(stream.viseme, np.int64)
    exp = np.asarray(stream.expression, np.int64)
    vals = np.asarray(stream.values, np.float32)
    if (mask == mask[0]).all():
        fast = _single_mask_integers(mask[0], frames, vis, exp, vals)
        if fast is not None:
            return out[0] + fast
        uniq, inv = mask[:1], np.zeros(T, np.int64)
    else:
        uniq, inv = np.unique(np.packbits(mask, axis=1), axis=0, return_inverse=True)
        inv = inv.reshape(-1)
    lines: list[str] = [""] * T    # every row belongs to exactly one mask group below
    masks: list[str] = [""] * T
    for g in range(uniq.shape[0]):
        rows = np.flatnonzero(inv == g)
        m = mask[rows[0]]  # rows of group g share this mask
        mline = " ".join("1" if x else "0" for x in m) + "\n"
        cols = np.flatnonzero(m[2:]) + 2
        parts = [frames[rows, None]]
        if m[0]:
            parts.append(vis[rows])
        if m[1]:
            parts.append(exp[rows])
        head = np.concatenate(parts, axis=1).tolist()
        body = _format_block(vals[rows[:, None], cols[None, :]])
        for r, h, bdy in zip(rows.tolist(), head, body):
            masks[r] = mline
            lines[r] = " ".join(map(str, h)) + (" " + bdy if bdy else "") + "\n"
    for mline, vline in zip(masks, lines):
        out.append(mline)
        out.append(vline)
    return "".join(out)


def write_fap(stream: FapStream, path: str | os.PathLike) -> None:
    """Write ``stream`` to ``path`` as canonical .fap text, atomically (nothing is left on failure)."""
    text = format_fap(stream)
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
