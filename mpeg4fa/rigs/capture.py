"""Weight curves in files: ARKit captures (Live Link Face CSV, JSON) and their checks (issue 24).

A :class:`Curves` is T frames of S shape weights (and A angles, ARKit only) at increasing times.  Readers
refuse unknown or duplicate columns, missing timecodes, times that do not increase, non-finite values and
weights outside 0..1 with a :class:`~mpeg4fa.errors.ParseError` at ``file:line:col``; ``lenient=True``
clamps weights into 0..1 (NaN -> the previous frame's value, 0 at the start) and reports each repair as a
Diagnostic in ``Curves.warnings`` instead.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import atomic_open
from ..errors import Diagnostic, ParseError
from . import _jsonpos
from .mapping import ARKIT_ANGLES, ARKIT_NAMES

#: frame rate of Live Link Face timecodes (HH:MM:SS:FF.fff counts frames of the capture's rate)
LIVE_LINK_FPS = 60.0
#: the shape names as Live Link Face's CSV header writes them (first letter capitalised)
LIVE_LINK_NAMES: tuple[str, ...] = tuple(n[0].upper() + n[1:] for n in ARKIT_NAMES)
_TC = re.compile(r"^(\d+):(\d\d):(\d\d)[:;](\d+(?:\.\d+)?)$")


@dataclass(eq=False)
class Curves:
    """times: (T,) float64 seconds, strictly increasing; weights: (T, S) float64 in 0..1; names: S shape
    names; present: (S,) bool (a column was in the file); angles: (T, A) float64 radians with angle_names
    and angles_present (A,); warnings: repairs made in lenient mode."""

    times: np.ndarray
    weights: np.ndarray
    names: list[str]
    present: np.ndarray
    angles: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    angle_names: list[str] = field(default_factory=list)
    angles_present: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    source: str = ""
    warnings: list[Diagnostic] = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return int(self.times.shape[0])


def parse_timecode(text: str, fps: float) -> float | None:
    """Seconds of a Live Link Face timecode ``HH:MM:SS:FF.fff`` (FF.fff = frames at ``fps``) or of a plain
    number of seconds; None when ``text`` is neither."""
    m = _TC.match(text.strip())
    if m:
        h, mi, s, fr = m.groups()
        return int(h) * 3600 + int(mi) * 60 + int(s) + float(fr) / fps
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def format_timecode(t: float, fps: float) -> str:
    """``HH:MM:SS:FF.fff`` for ``t`` seconds at ``fps`` frames per second (thousandths of a frame)."""
    whole = math.floor(t)
    milli = int(round((t - whole) * fps * 1000.0))        # thousandths of a frame within the second
    if milli >= int(round(fps * 1000.0)):
        whole, milli = whole + 1, 0
    frames, frac = divmod(milli, 1000)
    h, rem = divmod(int(whole), 3600)
    mi, s = divmod(rem, 60)
    return f"{h:02d}:{mi:02d}:{s:02d}:{frames:02d}.{frac:03d}"


class _Checker:
    """Shared value checks: ``where(t, s)`` gives (line, col) of frame t, column s."""

    def __init__(self, source: str, lenient: bool, where: Callable[[int, int], tuple[int, int]],
                 snippet: Callable[[int], str | None]) -> None:
        self.source, self.lenient, self.where, self.snippet = source, lenient, where, snippet
        self.warnings: list[Diagnostic] = []

    def error(self, msg: str, t: int, s: int) -> ParseError:
        line, col = self.where(t, s)
        return ParseError(msg, source=self.source, line=line, col=col, snippet=self.snippet(line))

    def warn(self, msg: str, t: int, s: int) -> None:
        line, col = self.where(t, s)
        self.warnings.append(Diagnostic(msg, self.source, line, col, code="rigs-lenient"))

    def times(self, times: np.ndarray) -> None:
        for t in np.flatnonzero(np.diff(times) <= 0).tolist():
            raise self.error(f"time {times[t + 1]:.6g} s does not increase (previous frame: {times[t]:.6g} s)",
                             t + 1, -1)

    def weights(self, w: np.ndarray, names: list[str], lo: float = 0.0, hi: float = 1.0) -> None:
        """Check (in lenient mode: repair in place) weights (T, S)."""
        bad = ~np.isfinite(w) | (w < lo) | (w > hi)
        for t, s in zip(*np.nonzero(bad)):
            v = w[t, s]
            if not np.isfinite(v):
                if not self.lenient:
                    raise self.error(f"{names[s]} is {v} (weights must be finite numbers; --lenient repairs)",
                                     t, s)
                w[t, s] = w[t - 1, s] if t > 0 else 0.0
                self.warn(f"{names[s]} is {v}: replaced by {w[t, s]:g} (the previous frame's value)", t, s)
            else:
                if not self.lenient:
                    raise self.error(f"{names[s]} = {v:g} is outside {lo:g}..{hi:g} (--lenient clamps)", t, s)
                w[t, s] = min(max(v, lo), hi)
                self.warn(f"{names[s]} = {v:g} clamped to {w[t, s]:g}", t, s)

    def finite(self, a: np.ndarray, names: list[str]) -> None:
        for t, s in zip(*np.nonzero(~np.isfinite(a))):
            if not self.lenient:
                raise self.error(f"{names[s]} is {a[t, s]} (angles must be finite numbers)", t, s)
            a[t, s] = a[t - 1, s] if t > 0 else 0.0
            self.warn(f"{names[s]} is not finite: replaced by {a[t, s]:g}", t, s)


def _read_text(path: str | Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParseError(f"cannot read: {getattr(exc, 'strerror', None) or exc}", source=str(path)) from None


def read_arkit(path: str | Path, *, lenient: bool = False, fps: float = LIVE_LINK_FPS) -> Curves:
    """An ARKit capture: Live Link Face CSV (``.csv``) or JSON (anything else), see :func:`parse_arkit_csv`
    and :func:`parse_arkit_json`."""
    text = _read_text(path)
    if str(path).lower().endswith(".csv") or text.lstrip().startswith("Timecode"):
        return parse_arkit_csv(text, str(path), lenient=lenient, fps=fps)
    return parse_arkit_json(text, str(path), lenient=lenient)


def parse_arkit_csv(text: str, source: str = "<csv>", *, lenient: bool = False,
                    fps: float = LIVE_LINK_FPS) -> Curves:
    """Live Link Face CSV: ``Timecode,BlendShapeCount,<52 shapes>,<9 angles>`` (columns in any order; shape
    names as ARKit (``eyeBlinkLeft``) or Live Link Face (``EyeBlinkLeft``) spell them; shapes or angles left
    out read as 0).  Timecodes ``HH:MM:SS:FF.fff`` at ``fps`` or plain seconds; times start at
    the first row's (0 s)."""
    lines = text.splitlines()
    rows = [(k + 1, ln) for k, ln in enumerate(lines) if ln.strip()]
    if not rows:
        raise ParseError("empty capture: no header line", source=source, line=1, col=1)
    hline, header = rows[0]
    cells = header.split(",")
    starts = np.concatenate([[0], np.cumsum([len(c) + 1 for c in cells])[:-1]]) + 1
    # Live Link Face writes the shapes capitalised (EyeBlinkLeft), ARKit's API does not (eyeBlinkLeft): both read
    known = {"Timecode": "Timecode", "BlendShapeCount": "BlendShapeCount",
             **{n: n for n in (*ARKIT_NAMES, *ARKIT_ANGLES)}, **dict(zip(LIVE_LINK_NAMES, ARKIT_NAMES))}
    col_of: dict[str, int] = {}
    for k, c in enumerate(cells):
        written = c.strip()
        name = known.get(written)
        if name is None:
            close = [n for n in known if n.lower() == written.lower()]
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParseError(f"unknown column {written!r}{hint}", source=source, line=hline,
                             col=int(starts[k]), snippet=header)
        if name in col_of:
            raise ParseError(f"duplicate column {written!r} (also field {col_of[name] + 1})", source=source,
                             line=hline, col=int(starts[k]), snippet=header)
        col_of[name] = k
    if "Timecode" not in col_of:
        raise ParseError("no Timecode column", source=source, line=hline, col=1, snippet=header)
    data = rows[1:]
    t_n = len(data)
    times = np.zeros(t_n)
    w = np.zeros((t_n, len(ARKIT_NAMES)))
    ang = np.zeros((t_n, len(ARKIT_ANGLES)))
    cell_starts: list[np.ndarray] = []
    shape_cols = [(s, col_of[n]) for s, n in enumerate(ARKIT_NAMES) if n in col_of]
    angle_cols = [(a, col_of[n]) for a, n in enumerate(ARKIT_ANGLES) if n in col_of]
    for t, (lno, ln) in enumerate(data):
        parts = ln.split(",")
        st = np.concatenate([[0], np.cumsum([len(c) + 1 for c in parts])[:-1]]) + 1
        cell_starts.append(st)
        if len(parts) != len(cells):
            raise ParseError(f"{len(parts)} fields; the header has {len(cells)}", source=source, line=lno,
                             col=int(st[min(len(parts), len(cells)) - 1]), snippet=ln)
        tc = parts[col_of["Timecode"]].strip()
        c0 = int(st[col_of["Timecode"]])
        if not tc:
            raise ParseError("missing timecode", source=source, line=lno, col=c0, snippet=ln)
        sec = parse_timecode(tc, fps)
        if sec is None:
            raise ParseError(f"bad timecode {tc!r} (expected HH:MM:SS:FF.fff or seconds)", source=source,
                             line=lno, col=c0, snippet=ln)
        times[t] = sec
        for arr, cols, names in ((w, shape_cols, ARKIT_NAMES), (ang, angle_cols, ARKIT_ANGLES)):
            for s, k in cols:
                cell = parts[k].strip()
                try:
                    arr[t, s] = float(cell)
                except ValueError:
                    raise ParseError(f"{names[s]}: {cell!r} is not a number", source=source, line=lno,
                                     col=int(st[k]), snippet=ln) from None
    col_index = {s: k for s, k in shape_cols}
    acol_index = {a: k for a, k in angle_cols}

    def where_w(t: int, s: int) -> tuple[int, int]:
        k = col_of["Timecode"] if s < 0 else col_index[s]
        return data[t][0], int(cell_starts[t][k])

    def where_a(t: int, a: int) -> tuple[int, int]:
        return data[t][0], int(cell_starts[t][acol_index[a]])

    def snippet(line: int) -> str | None:
        return lines[line - 1] if 0 < line <= len(lines) else None

    chk = _Checker(source, lenient, where_w, snippet)
    chk.times(times)
    chk.weights(w, list(ARKIT_NAMES))
    chk_a = _Checker(source, lenient, where_a, snippet)
    chk_a.finite(ang, list(ARKIT_ANGLES))
    present = np.array([n in col_of for n in ARKIT_NAMES])
    apresent = np.array([n in col_of for n in ARKIT_ANGLES])
    return Curves(times - (times[0] if t_n else 0.0), w, list(ARKIT_NAMES), present, ang, list(ARKIT_ANGLES),
                  apresent, source, chk.warnings + chk_a.warnings)


def _frames_json(doc: object, pos: _jsonpos.Positions) -> tuple[list, tuple]:
    if isinstance(doc, dict) and "frames" in doc:
        if not isinstance(doc["frames"], list):
            raise pos.error("`frames` must be a list", ("frames",))
        return doc["frames"], ("frames",)
    if isinstance(doc, list):
        return doc, ()
    raise pos.error("expected a list of frames or an object with `frames`")


def parse_weight_json(text: str, source: str, names: tuple[str, ...], *, lenient: bool = False,
                      angle_names: tuple[str, ...] = (), aliases: dict[str, str] | None = None,
                      weights_keys: tuple[str, ...] = ("weights", "blendShapes", "blendshapes", "visemes")
                      ) -> Curves:
    """Frames of named weights as JSON: ``{"frames": [...]}`` or a list of frames, each
    ``{"time": s, "weights": {name: w} | [w...], "angles": {name: rad} | [...]}`` (``time`` may be
    ``timestamp`` or ``t``; ``weights`` may be ``blendShapes`` or ``visemes``; a list of weights follows the
    top-level ``names`` order or ``names``)."""
    doc, pos = _jsonpos.loads(text, source)
    frames, base = _frames_json(doc, pos)
    order = list(names)
    if isinstance(doc, dict) and isinstance(doc.get("names"), list):
        order = doc["names"]
        for k, n in enumerate(order):
            if n not in names and (aliases or {}).get(n) not in names:
                raise pos.error(f"unknown name {n!r}", ("names", k))
        if len(set(order)) != len(order):
            dup = next(n for k, n in enumerate(order) if n in order[:k])
            raise pos.error(f"duplicate name {dup!r}", ("names", order.index(dup, order.index(dup) + 1)))
    aorder = list(angle_names)
    if isinstance(doc, dict) and isinstance(doc.get("angleNames"), list):
        aorder = doc["angleNames"]
    t_n = len(frames)
    times = np.zeros(t_n)
    w = np.zeros((t_n, len(names)))
    ang = np.zeros((t_n, len(angle_names)))
    present = np.zeros(len(names), bool)
    apresent = np.zeros(len(angle_names), bool)
    wpath: dict[tuple[int, int], tuple] = {}
    apath: dict[tuple[int, int], tuple] = {}

    def index(n: object, valid: tuple[str, ...], p: tuple) -> int:
        key = (aliases or {}).get(n, n) if isinstance(n, str) else n
        if key not in valid:
            close = [v for v in valid if isinstance(n, str) and v.lower() == n.lower()]
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise pos.error(f"unknown name {n!r}{hint}", p)
        return valid.index(key)

    def number(v: object, p: tuple, what: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise pos.error(f"{what} must be a number, not {v!r}", p)
        return float(v)

    for t, fr in enumerate(frames):
        fp = base + (t,)
        if not isinstance(fr, dict):
            raise pos.error("a frame must be an object", fp)
        tk = next((k for k in ("time", "timestamp", "t") if k in fr), None)
        if tk is None:
            raise pos.error("frame without a time (`time` in seconds)", fp)
        if isinstance(fr[tk], str):
            sec = parse_timecode(fr[tk], LIVE_LINK_FPS)
            if sec is None:
                raise pos.error(f"bad timecode {fr[tk]!r}", fp + (tk,))
            times[t] = sec
        else:
            times[t] = number(fr[tk], fp + (tk,), "time")
            if not math.isfinite(times[t]):
                raise pos.error("time is not finite", fp + (tk,))
        wk = next((k for k in weights_keys if k in fr), None)
        for key, valid, ordr, arr, pres, paths in (
                (wk, names, order, w, present, wpath),
                ("angles" if "angles" in fr else None, angle_names, aorder, ang, apresent, apath)):
            if key is None:
                continue
            val = fr[key]
            if isinstance(val, dict):
                for n, x in val.items():
                    k = index(n, valid, fp + (key, n))
                    arr[t, k] = number(x, fp + (key, n), n)
                    pres[k] = True
                    paths[(t, k)] = fp + (key, n)
            elif isinstance(val, list):
                if len(val) != len(ordr):
                    raise pos.error(f"{len(val)} values; expected {len(ordr)} ({key} in the `names` order)",
                                    fp + (key,))
                for j, x in enumerate(val):
                    k = index(ordr[j], valid, fp + (key, j))
                    arr[t, k] = number(x, fp + (key, j), ordr[j])
                    pres[k] = True
                    paths[(t, k)] = fp + (key, j)
            else:
                raise pos.error(f"`{key}` must be an object or a list", fp + (key,))

    def where(paths: dict) -> Callable[[int, int], tuple[int, int]]:
        def f(t: int, s: int) -> tuple[int, int]:
            p = paths.get((t, s)) if s >= 0 else None
            return pos.line(p if p is not None else base + (t,))
        return f

    lines = text.splitlines()

    def snippet(line: int) -> str | None:
        return lines[line - 1] if 0 < line <= len(lines) else None

    chk = _Checker(source, lenient, where(wpath), snippet)
    chk.times(times)
    chk.weights(w, list(names))
    chk_a = _Checker(source, lenient, where(apath), snippet)
    chk_a.finite(ang, list(angle_names))
    return Curves(times - (times[0] if t_n else 0.0), w, list(names), present, ang, list(angle_names), apresent,
                  source, chk.warnings + chk_a.warnings)


def parse_arkit_json(text: str, source: str = "<json>", *, lenient: bool = False) -> Curves:
    """ARKit weights as JSON (:func:`parse_weight_json` with the 52 names and 9 angles)."""
    return parse_weight_json(text, source, ARKIT_NAMES, lenient=lenient, angle_names=ARKIT_ANGLES)


def _num(v: float) -> str:
    return f"{v:.6f}".rstrip("0").rstrip(".") if v else "0"


def write_arkit_csv(curves: Curves, path: str | Path, fps: float = LIVE_LINK_FPS) -> None:
    """Live Link Face CSV: ``Timecode,BlendShapeCount`` (52 + 9 = 61), the 52 shapes (capitalised as Live Link
    Face writes them: ``EyeBlinkLeft``), the 9 angles.
    Timecodes count frames of :data:`LIVE_LINK_FPS` (what Live Link Face and our reader assume) with the
    fraction of a frame after the point, whatever the stream's rate; ``fps`` is unused (kept for symmetry)."""
    with atomic_open(path) as f:
        f.write(",".join(["Timecode", "BlendShapeCount", *LIVE_LINK_NAMES, *ARKIT_ANGLES]) + "\n")
        n = len(ARKIT_NAMES) + len(ARKIT_ANGLES)
        for t in range(curves.n_frames):
            vals = [_num(float(x)) for x in curves.weights[t]] + [_num(float(x)) for x in curves.angles[t]]
            f.write(",".join([format_timecode(float(curves.times[t]), LIVE_LINK_FPS), str(n), *vals]) + "\n")


def write_weight_json(curves: Curves, path: str | Path, fps: float, kind: str) -> None:
    """``{"format": "mpeg4fa.KIND", "fps", "names", "angleNames", "frames": [{"time", "weights", "angles"}]}``
    (weights in the ``names`` order; what :func:`parse_weight_json` reads)."""
    import json

    frames = []
    for t in range(curves.n_frames):
        fr: dict = {"time": round(float(curves.times[t]), 6),
                    "weights": [round(float(x), 6) for x in curves.weights[t]]}
        if curves.angle_names:
            fr["angles"] = [round(float(x), 6) for x in curves.angles[t]]
        frames.append(fr)
    doc: dict = {"format": f"mpeg4fa.{kind}", "fps": fps, "names": curves.names}
    if curves.angle_names:
        doc["angleNames"] = curves.angle_names
    doc["frames"] = frames
    with atomic_open(path) as f:
        f.write(json.dumps(doc, separators=(",", ":")) + "\n")
