"""Rig mapping tables (``facedefs/rigs/*.toml``): ARKit's 52 shapes and the Oculus visemes as FAP
combinations, Rhubarb's cues as visemes (issue 24; docs/rigs.md).

A :class:`Rig` holds a matrix M (S, 68): row s = the low-level FAP values (FAP units; column i = FAP i+1)
that mean weight 1.0 of shape s, so a weight vector w (S,) stands for the FAP vector ``w @ M``.  Tables are
loaded from the shipped files, optionally overridden row by row with a user file (``--map FILE``).  Every
problem in a table raises :class:`~mpeg4fa.errors.ParseError` at its ``file:line:col``.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import spec
from ..errors import ParseError

#: Apple ARKit's blendshapes in Live Link Face's CSV order (../shared/BRIDGES.md).
ARKIT_NAMES: tuple[str, ...] = tuple("""
eyeBlinkLeft eyeLookDownLeft eyeLookInLeft eyeLookOutLeft eyeLookUpLeft eyeSquintLeft eyeWideLeft eyeBlinkRight
eyeLookDownRight eyeLookInRight eyeLookOutRight eyeLookUpRight eyeSquintRight eyeWideRight jawForward jawLeft
jawRight jawOpen mouthClose mouthFunnel mouthPucker mouthLeft mouthRight mouthSmileLeft mouthSmileRight
mouthFrownLeft mouthFrownRight mouthDimpleLeft mouthDimpleRight mouthStretchLeft mouthStretchRight
mouthRollLower mouthRollUpper mouthShrugLower mouthShrugUpper mouthPressLeft mouthPressRight mouthLowerDownLeft
mouthLowerDownRight mouthUpperUpLeft mouthUpperUpRight browDownLeft browDownRight browInnerUp browOuterUpLeft
browOuterUpRight cheekPuff cheekSquintLeft cheekSquintRight noseSneerLeft noseSneerRight tongueOut""".split())
#: The head and eye angle columns of Live Link Face's CSV after the 52 shapes (radians).
ARKIT_ANGLES: tuple[str, ...] = ("HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll",
                                 "RightEyeYaw", "RightEyePitch", "RightEyeRoll")
#: Oculus/OVR LipSync visemes; index k = MPEG-4 viseme_select k.
OCULUS_NAMES: tuple[str, ...] = ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih",
                                 "oh", "ou")
RHUBARB_CUES: tuple[str, ...] = ("A", "B", "C", "D", "E", "F", "G", "H", "X")
RIGS = ("arkit", "oculus", "rhubarb")


@dataclass(frozen=True)
class Angle:
    """One angle column: FAP value = ``scale`` × angle in radians (``fap`` 0: no FAP)."""

    name: str
    fap: int
    scale: float


@dataclass(eq=False)
class Rig:
    """A shape rig as FAP combinations.

    name: "arkit" | "oculus"; shapes: S names; matrix: (S, 68) float64 FAP values at weight 1.0;
    sources: per shape the row's source/reasoning; angles: ARKit's angle columns; numbers: per shape the MPEG-4
    viseme_select (Oculus; -1 for ARKit); azure/polly: viseme-id tables (Oculus); path: where it was read.
    """

    name: str
    shapes: list[str]
    matrix: np.ndarray
    sources: list[str]
    angles: list[Angle] = field(default_factory=list)
    numbers: list[int] = field(default_factory=list)
    azure: dict[int, str] = field(default_factory=dict)
    polly: dict[str, str] = field(default_factory=dict)
    path: str = ""

    @property
    def covered(self) -> np.ndarray:
        """(68,) bool: FAPs that some shape uses."""
        return np.any(self.matrix != 0, axis=0)

    def index(self, name: str) -> int:
        return self.shapes.index(name)

    def morph_names(self, s: int) -> list[str]:
        """Morph-target names that stand for shape ``s`` in an avatar (ARKit: the name; Oculus:
        ``viseme_XX`` and ``XX``)."""
        n = self.shapes[s]
        return [f"viseme_{n}", n] if self.name == "oculus" else [n]


@dataclass(eq=False)
class Cues:
    """Rhubarb's cues: ``of_viseme`` (15,) cue index per Oculus viseme; ``viseme`` (9,) the viseme of each cue."""

    names: list[str]
    of_viseme: np.ndarray
    viseme: np.ndarray
    sources: list[str]
    path: str = ""


class _Text:
    """Positions in a TOML text: the line of ``[table.name]`` and of a key below it."""

    def __init__(self, text: str, source: str) -> None:
        self.lines = text.splitlines()
        self.source = source

    def header(self, table: str, name: str) -> int:
        pat = re.compile(r"^\s*\[\s*" + re.escape(table) + r"\s*\.\s*\"?" + re.escape(name) + r"\"?\s*\]")
        for i, ln in enumerate(self.lines):
            if pat.match(ln):
                return i
        return -1

    def where(self, table: str, name: str | None = None, key: str | None = None) -> tuple[int, int]:
        """1-based (line, col) of ``key`` under ``[table.name]`` (or of the header, or line 1)."""
        start = self.header(table, name) if name is not None else -1
        if start < 0 and name is None:
            pat = re.compile(r"^\s*\[\s*" + re.escape(table) + r"\s*\]")
            start = next((i for i, ln in enumerate(self.lines) if pat.match(ln)), -1)
        if start < 0:
            return 1, 1
        if key is not None:
            kpat = re.compile(r"(?<![\w\"])\"?" + re.escape(key) + r"\"?\s*=")
            for i in range(start + 1, len(self.lines)):
                if self.lines[i].lstrip().startswith("["):
                    break
                m = kpat.search(self.lines[i])
                if m:
                    return i + 1, m.start() + 1
        return start + 1, 1

    def error(self, msg: str, table: str, name: str | None = None, key: str | None = None) -> ParseError:
        line, col = self.where(table, name, key)
        snippet = self.lines[line - 1] if 0 < line <= len(self.lines) else None
        return ParseError(msg, source=self.source, line=line, col=col, snippet=snippet)


def _read(path: str | Path | None, rig: str) -> tuple[dict[str, Any], _Text]:
    if path is None:
        from .._data import data_dir

        res = data_dir("facedefs").joinpath("rigs").joinpath(f"{rig}.toml")
        text, src = res.read_text(encoding="utf-8"), f"facedefs/rigs/{rig}.toml"
    else:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ParseError(f"cannot read the mapping: {getattr(exc, 'strerror', None) or exc}",
                             source=str(p)) from None
        src = str(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(exc))
        line, col = getattr(exc, "lineno", None), getattr(exc, "colno", None)
        if line is None:
            m = re.search(r"at line (\d+), column (\d+)", str(exc))
            line, col = (int(m.group(1)), int(m.group(2))) if m else (1, 1)
        lines = text.splitlines()
        raise ParseError(f"invalid TOML: {msg}", source=src, line=line, col=col,
                         snippet=lines[line - 1] if 0 < line <= len(lines) else None) from None
    t = _Text(text, src)
    if data.get("rig", rig) != rig:
        raise t.error(f"this is a {data.get('rig')!r} mapping, not {rig!r}", "rig")
    return data, t


def _fap_id(key: Any, t: _Text, table: str, name: str, k: str, allow_zero: bool = False) -> int:
    if isinstance(key, int) and not isinstance(key, bool):
        fid = key
    elif isinstance(key, str) and key.isdigit():
        fid = int(key)
    elif isinstance(key, str):
        try:
            fid = spec.fap(key).id
        except (KeyError, ValueError):
            raise t.error(f"unknown FAP {key!r} (a name from spec/faps.csv or a number 3..68)", table, name,
                          k) from None
    else:
        raise t.error(f"a FAP is a name or a number, not {key!r}", table, name, k)
    if fid == 0 and allow_zero:
        return 0
    if not 3 <= fid <= 68:
        raise t.error(f"FAP {fid} is not a low-level FAP (3..68)", table, name, k)
    return fid


def _faps_row(faps: Any, t: _Text, table: str, name: str) -> np.ndarray:
    if not isinstance(faps, dict):
        raise t.error("`faps` must be a table {fap_name = value, ...}", table, name, "faps")
    row = np.zeros(68)
    for k, v in faps.items():
        fid = _fap_id(k, t, table, name, k)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise t.error(f"FAP value of {k!r} must be a finite number, not {v!r}", table, name, k)
        row[fid - 1] = float(v)
    return row


def _shape_rows(data: dict, t: _Text, table: str, known: tuple[str, ...]) -> dict[str, tuple[dict, _Text]]:
    rows = data.get(table, {})
    if not isinstance(rows, dict):
        raise t.error(f"[{table}.NAME] tables expected", table)
    out = {}
    for name, row in rows.items():
        if name not in known:
            close = [k for k in known if k.lower() == name.lower()]
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise t.error(f"unknown {table} {name!r}{hint}", table, name)
        if not isinstance(row, dict):
            raise t.error(f"[{table}.{name}] must be a table", table, name)
        out[name] = (row, t)
    return out


def _highlevel_visemes() -> dict[int, np.ndarray]:
    from .._data import data_dir

    data = tomllib.loads(data_dir("facedefs").joinpath("highlevel.toml").read_text(encoding="utf-8"))
    out = {}
    for k, row in data.get("viseme", {}).items():
        v = np.zeros(68)
        for f, val in row.get("faps", {}).items():
            v[int(f) - 1] = float(val)
        out[int(k)] = v
    return out


def load_rig(rig: str, override: str | Path | None = None) -> Rig:
    """The shipped ``arkit`` or ``oculus`` mapping, with the rows of ``override`` (a user TOML) replacing
    the shipped ones.  Raises ParseError (file:line:col) for bad tables."""
    if rig not in ("arkit", "oculus"):
        raise ValueError(f"load_rig takes 'arkit' or 'oculus', not {rig!r}")
    layers = [_read(None, rig)] + ([_read(override, rig)] if override is not None else [])
    table, known = ("shape", ARKIT_NAMES) if rig == "arkit" else ("viseme", OCULUS_NAMES)
    rows: dict[str, tuple[dict, _Text]] = {}
    angles: dict[str, tuple[dict, _Text]] = {}
    azure: dict[int, str] = {}
    polly: dict[str, str] = {}
    for data, t in layers:
        rows.update(_shape_rows(data, t, table, known))
        if rig == "arkit":
            angles.update(_shape_rows(data, t, "angle", ARKIT_ANGLES))
        for k, v in data.get("azure", {}).items():
            if not (str(k).isdigit() and 0 <= int(k) <= 21) or v not in OCULUS_NAMES:
                raise t.error(f"[azure] maps an id 0..21 to an Oculus viseme name, not {k} = {v!r}", "azure",
                              None, str(k))
            azure[int(k)] = v
        for k, v in data.get("polly", {}).items():
            if v not in OCULUS_NAMES:
                raise t.error(f"[polly] maps a Polly viseme to an Oculus viseme name, not {v!r}", "polly", None, k)
            polly[k] = v
    hl = _highlevel_visemes() if rig == "oculus" else {}
    mat = np.zeros((len(known), 68))
    sources, numbers = [], []
    for s, name in enumerate(known):
        if name not in rows:
            raise layers[0][1].error(f"the {rig} mapping has no row for {name!r}", table)
        row, t = rows[name]
        extra = set(row) - {"faps", "source", "number"}
        if extra:
            k = sorted(extra)[0]
            raise t.error(f"unknown key {k!r} in [{table}.{name}] (faps, source{', number' if rig == 'oculus' else ''})",
                          table, name, k)
        if rig == "oculus":
            num = row.get("number", s)
            if num != s:
                raise t.error(f"viseme {name} is MPEG-4 viseme_select {s}, not {num!r}", table, name, "number")
            numbers.append(s)
            mat[s] = _faps_row(row["faps"], t, table, name) if "faps" in row else hl.get(s, np.zeros(68))
        else:
            if "faps" not in row:
                raise t.error(f"[{table}.{name}] needs `faps`", table, name)
            mat[s] = _faps_row(row["faps"], t, table, name)
            numbers.append(-1)
        src = row.get("source", "")
        if not isinstance(src, str):
            raise t.error("`source` must be a string", table, name, "source")
        sources.append(src)
    ang: list[Angle] = []
    if rig == "arkit":
        for name in ARKIT_ANGLES:
            if name not in angles:
                raise layers[0][1].error(f"the arkit mapping has no [angle.{name}]", "angle")
            row, t = angles[name]
            fid = _fap_id(row.get("fap", 0), t, "angle", name, "fap", allow_zero=True)
            sc = row.get("scale", 0)
            if isinstance(sc, bool) or not isinstance(sc, (int, float)) or not np.isfinite(sc):
                raise t.error(f"scale must be a finite number, not {sc!r}", "angle", name, "scale")
            ang.append(Angle(name, fid, float(sc)))
    return Rig(rig, list(known), mat, sources, ang, numbers, azure, polly,
               path=layers[-1][1].source)


def load_cues(override: str | Path | None = None) -> Cues:
    """Rhubarb's cues (``facedefs/rigs/rhubarb.toml``, rows replaced by ``override``)."""
    layers = [_read(None, "rhubarb")] + ([_read(override, "rhubarb")] if override is not None else [])
    rows: dict[str, tuple[dict, _Text]] = {}
    for data, t in layers:
        rows.update(_shape_rows(data, t, "cue", RHUBARB_CUES))
    of_viseme = np.full(len(OCULUS_NAMES), -1, np.int64)
    vis = np.zeros(len(RHUBARB_CUES), np.int64)
    sources = []
    for c, name in enumerate(RHUBARB_CUES):
        if name not in rows:
            raise layers[0][1].error(f"the rhubarb mapping has no row for cue {name!r}", "cue")
        row, t = rows[name]
        vl = row.get("visemes", [])
        if not isinstance(vl, list) or any(v not in OCULUS_NAMES for v in vl):
            raise t.error(f"`visemes` must list Oculus viseme names ({' '.join(OCULUS_NAMES)})", "cue", name,
                          "visemes")
        for v in vl:
            of_viseme[OCULUS_NAMES.index(v)] = c
        v1 = row.get("viseme")
        if v1 not in OCULUS_NAMES:
            raise t.error(f"`viseme` must be an Oculus viseme name, not {v1!r}", "cue", name, "viseme")
        vis[c] = OCULUS_NAMES.index(v1)
        sources.append(str(row.get("source", "")))
    missing = [OCULUS_NAMES[i] for i in np.flatnonzero(of_viseme < 0)]
    if missing:
        raise layers[-1][1].error(f"visemes {' '.join(missing)} belong to no cue", "cue")
    return Cues(list(RHUBARB_CUES), of_viseme, vis, sources, path=layers[-1][1].source)
