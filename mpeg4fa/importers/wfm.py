"""Reader for CANDIDE ``.wfm`` wireframe files (CANDIDE-3 and its stripped variant).

Sections, each introduced by a ``# NAME:`` line: VERTEX LIST (count, ``x y z`` lines), FACE LIST (count,
``a b c`` lines, 0-based), ANIMATION UNITS LIST and SHAPE UNITS LIST (count, then per unit: ``#`` comment
lines naming it — in CANDIDE-3.1.6 also ``# FAP <n> <name>`` and a FAPU line —, a vertex count and ``vertex
dx dy dz`` lines), ANIMATION PARAMETERS / SHAPE PARAMETERS (either one value per unit, or a count followed
by ``index value`` pairs), TEXTURE (``u v`` per vertex, or a count of ``vertex u v`` lines and a texture file
name), GLOBAL MOTION (three lines of three numbers), END OF FILE.  Bytes that are not UTF-8 are read as
Latin-1; ``//`` lines inside unit lists are skipped.  Every malformed line is a ParseError with its line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import read_text_lenient
from ..errors import ParseError

_SECTION = re.compile(r"#\s*([A-Z][A-Z ]+[A-Z])\s*:\s*$")
_FAP = re.compile(r"#\s*FAP\s+(\d+)\s*(\S*)")


@dataclass(eq=False)
class Unit:
    """An animation or shape unit: ``name``, ``indices`` (K,) int64, ``deltas`` (K, 3) float64 per unit of the
    parameter; ``fap`` (FAP number and FAPU name) where CANDIDE-3.1.6 annotates the unit with a FAP."""

    name: str
    indices: np.ndarray
    deltas: np.ndarray
    fap: tuple[int, str] | None = None
    line: int = 0


@dataclass(eq=False)
class Wfm:
    """A CANDIDE model: vertices (N, 3) float64, faces (F, 3) int64, units, parameters, texture coords."""

    vertices: np.ndarray
    faces: np.ndarray
    animation_units: list[Unit]
    shape_units: list[Unit]
    animation_params: np.ndarray
    shape_params: np.ndarray
    texcoords: np.ndarray | None = None
    texture_file: str = ""
    global_motion: np.ndarray | None = None
    source: str = "<wfm>"
    comments: list[str] = field(default_factory=list)

    def shaped(self, values: dict[str, float] | None = None) -> np.ndarray:
        """Vertices with shape units applied (``vertex + Σ s_k · d_k``); ``values`` by unit name override the
        file's shape parameters."""
        V = self.vertices.copy()
        params = dict(zip((u.name for u in self.shape_units), self.shape_params))
        for name, value in (values or {}).items():
            if name not in params:
                raise ParseError(f"unknown shape unit {name!r}; known: {', '.join(params)}", source=self.source)
            params[name] = value
        for u in self.shape_units:
            s = params[u.name]
            if s:
                np.add.at(V, u.indices, s * u.deltas)
        return V


class _Lines:
    def __init__(self, text: str, source: str) -> None:
        self.lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
        self.i = 0
        self.source = source

    def err(self, msg: str, line: int | None = None, col: int = 1) -> ParseError:
        n = self.i if line is None else line
        snippet = self.lines[n - 1] if 0 < n <= len(self.lines) else None
        return ParseError(msg, source=self.source, line=n, col=col, snippet=snippet)

    def next_data(self, what: str, allow_comment: bool = False) -> tuple[str, int]:
        """Next non-blank line that is not a ``//`` note (and not a ``#`` line unless allowed)."""
        while self.i < len(self.lines):
            raw = self.lines[self.i]
            self.i += 1
            s = raw.strip()
            if not s or s.startswith("//"):
                continue
            if s.startswith("#") and not allow_comment:
                raise self.err(f"expected {what}, found the comment/section line {s!r}")
            return s, self.i
        raise self.err(f"unexpected end of file; expected {what}", len(self.lines))

    def numbers(self, what: str, count: int | None, ints: bool = False) -> tuple[list, int]:
        s, n = self.next_data(what)
        toks = s.split()
        if count is not None and len(toks) != count:
            raise self.err(f"expected {what} ({count} numbers), found {len(toks)}: {s!r}", n)
        out = []
        col = 1
        for t in toks:
            col = self.lines[n - 1].find(t, col - 1) + 1
            try:
                v = int(t) if ints else float(t)
            except ValueError:
                raise self.err(f"{t!r} is not {'an integer' if ints else 'a number'} ({what})", n, col) from None
            if not ints and not math.isfinite(v):
                raise self.err(f"{t!r} is not a finite number ({what})", n, col)
            out.append(v)
        return out, n


def parse_wfm(text: str, source: str = "<wfm>") -> Wfm:
    """Parse a CANDIDE ``.wfm`` text (see the module docstring)."""
    L = _Lines(text, source)
    sections: dict[str, Any] = {}  # heterogeneous: vertex array, face rows, units, raw blocks
    comments: list[str] = []
    while L.i < len(L.lines):
        raw = L.lines[L.i].strip()
        L.i += 1
        if not raw:
            continue
        m = _SECTION.match(raw)
        if not m:
            if raw.startswith("#") or raw.startswith("//"):
                comments.append(raw)
                continue
            raise L.err(f"expected a '# SECTION:' line, found {raw!r}")
        name = m.group(1).strip()
        if name == "END OF FILE":
            break
        if name == "VERTEX LIST":
            (n,), _ = L.numbers("the vertex count", 1, ints=True)
            sections[name] = np.array([L.numbers("a vertex 'x y z'", 3)[0] for _ in range(n)], float).reshape(-1, 3)
        elif name == "FACE LIST":
            (n,), _ = L.numbers("the face count", 1, ints=True)
            rows = []
            for _ in range(n):
                vals, ln = L.numbers("a face 'v0 v1 v2'", 3, ints=True)
                rows.append((vals, ln))
            sections[name] = rows
        elif name in ("ANIMATION UNITS LIST", "SHAPE UNITS LIST"):
            sections[name] = _units(L)
        elif name in ("ANIMATION PARAMETERS", "SHAPE PARAMETERS", "TEXTURE", "GLOBAL MOTION"):
            sections[name] = _raw_block(L)
        else:
            raise L.err(f"unknown section {name!r}")
    if "VERTEX LIST" not in sections or "FACE LIST" not in sections:
        raise L.err("the file has no '# VERTEX LIST:' and '# FACE LIST:' sections", 1)
    V = sections["VERTEX LIST"]
    nv = len(V)
    faces = []
    for vals, ln in sections["FACE LIST"]:
        for k, v in enumerate(vals):
            if not 0 <= v < nv:
                raise L.err(f"face vertex {v} is outside 0..{nv - 1}", ln)
        faces.append(vals)
    au = sections.get("ANIMATION UNITS LIST", [])
    su = sections.get("SHAPE UNITS LIST", [])
    for u in au + su:
        bad = np.nonzero((u.indices < 0) | (u.indices >= nv))[0]
        if len(bad):
            raise L.err(f"unit {u.name!r}: vertex {u.indices[bad[0]]} is outside 0..{nv - 1}", u.line)
    ap = _params(L, sections.get("ANIMATION PARAMETERS"), len(au), "animation")
    sp = _params(L, sections.get("SHAPE PARAMETERS"), len(su), "shape")
    tex, tex_file = _texture(L, sections.get("TEXTURE"), nv)
    gm = None
    if "GLOBAL MOTION" in sections:
        rows = sections["GLOBAL MOTION"]
        try:
            gm = np.array([[float(t) for t in r.split()] for r, _ in rows], float)
        except ValueError:
            raise L.err("GLOBAL MOTION must hold numbers", rows[0][1] if rows else L.i) from None
    return Wfm(V, np.asarray(faces, np.int64).reshape(-1, 3), au, su, ap, sp, tex, tex_file, gm, source, comments)


def _units(L: _Lines) -> list[Unit]:
    (n,), _ = L.numbers("the unit count", 1, ints=True)
    units: list[Unit] = []
    while len(units) < n:
        name, fap, line = "", None, 0
        # comment lines naming the unit (and its FAP); stop at the vertex count
        while True:
            if L.i >= len(L.lines):
                raise L.err(f"expected {n} units, found {len(units)}", len(L.lines))
            s = L.lines[L.i].strip()
            if not s or s.startswith("//"):
                L.i += 1
                continue
            if _SECTION.match(s):
                # fewer blocks than the count says: keep what is there
                return units
            if s.startswith("#"):
                L.i += 1
                m = _FAP.match(s)
                if m:
                    fap = (int(m.group(1)), "")
                    name = name or s.lstrip("# ").strip()
                elif fap is not None and fap[1] == "" and s.lstrip("# ").strip() in ("IRISD", "ES", "ENS", "MNS", "MW", "AU"):
                    fap = (fap[0], s.lstrip("# ").strip())
                else:
                    name = s.lstrip("# ").strip()
                continue
            break
        (k,), line = L.numbers(f"the vertex count of unit {name!r}", 1, ints=True)
        idx, d = [], []
        for _ in range(k):
            vals, ln = L.numbers(f"a line 'vertex dx dy dz' of unit {name!r}", 4)
            if not float(vals[0]).is_integer():
                raise L.err(f"vertex index {vals[0]} is not an integer", ln)
            idx.append(int(vals[0]))
            d.append(vals[1:])
        units.append(Unit(name or f"unit{len(units)}", np.asarray(idx, np.int64),
                          np.asarray(d, float).reshape(-1, 3), fap, line))
    return units


def _raw_block(L: _Lines) -> list[tuple[str, int]]:
    rows = []
    while L.i < len(L.lines):
        s = L.lines[L.i].strip()
        if _SECTION.match(s):
            break
        L.i += 1
        if s and not s.startswith("#") and not s.startswith("//"):
            rows.append((s, L.i))
    return rows


def _params(L: _Lines, rows, n_units: int, kind: str) -> np.ndarray:
    out = np.zeros(n_units)
    if not rows:
        return out
    toks = [r.split() for r, _ in rows]
    try:
        if all(len(t) == 1 for t in toks) and len(toks) == n_units:
            out[:] = [float(t[0]) for t in toks]
        else:  # count, then 'index value' pairs (CANDIDE-3.1.6)
            count = int(toks[0][0])
            for (s, ln), t in zip(rows[1:count + 1], toks[1:count + 1]):
                i = int(t[0])
                if not 0 <= i < n_units:
                    raise L.err(f"{kind} parameter index {i} is outside 0..{n_units - 1}", ln)
                out[i] = float(t[1])
    except (ValueError, IndexError):
        raise L.err(f"malformed {kind} parameters", rows[0][1]) from None
    if not np.all(np.isfinite(out)):
        raise L.err(f"{kind} parameters hold a non-finite number", rows[0][1])
    return out


def _texture(L: _Lines, rows, nv: int) -> tuple[np.ndarray | None, str]:
    if not rows:
        return None, ""
    toks = [r.split() for r, _ in rows]
    uv = np.zeros((nv, 2))
    name = ""
    try:
        if len(toks) == nv and all(len(t) == 2 for t in toks):
            uv[:] = [[float(a), float(b)] for a, b in toks]
        else:
            count = int(toks[0][0])
            for (s, ln), t in zip(rows[1:count + 1], toks[1:count + 1]):
                v = int(t[0])
                if not 0 <= v < nv:
                    raise L.err(f"texture vertex {v} is outside 0..{nv - 1}", ln)
                uv[v] = (float(t[1]), float(t[2]))
            if len(rows) > count + 1:
                name = rows[count + 1][0]
    except (ValueError, IndexError):
        raise L.err("malformed TEXTURE section", rows[0][1]) from None
    return uv, name


def read_wfm(path: str | Path) -> Wfm:
    """Read a ``.wfm`` file (UTF-8, or Latin-1 when not valid UTF-8)."""
    text = read_text_lenient(path)
    return parse_wfm(text, str(path))
