"""A JSON reader that remembers where each value starts, so that a bad weight in a capture file is reported
at its ``file:line:col`` (the standard library's ``json`` keeps no positions)."""

from __future__ import annotations

import json
import re
from json.decoder import scanstring  # type: ignore[attr-defined]  # C speed-up, not in typeshed
from typing import Any

from ..errors import ParseError, line_col

_NUMBER = re.compile(r"-?(?:0|[1-9]\d*)(?:\.\d+)?(?:[eE][-+]?\d+)?")
_WS = re.compile(r"[ \t\n\r]*")


def _skip_ws(doc: str, i: int) -> int:
    """Index of the first non-whitespace character at or after ``i``."""
    m = _WS.match(doc, i)
    return m.end() if m else i
_LITERALS = {"true": True, "false": False, "null": None, "NaN": float("nan"), "Infinity": float("inf"),
             "-Infinity": float("-inf")}
MAX_DEPTH = 64


class Positions:
    """Character offsets of values by path (a tuple of keys and indices)."""

    def __init__(self, doc: str, source: str) -> None:
        self.doc = doc
        self.source = source
        self.offsets: dict[tuple, int] = {}

    def error(self, msg: str, path: tuple = ()) -> ParseError:
        pos = self.offsets.get(path)
        while pos is None and path:
            path = path[:-1]
            pos = self.offsets.get(path)
        return ParseError(msg, self.doc, pos or 0, self.source)

    def line(self, path: tuple) -> tuple[int, int]:
        return line_col(self.doc, self.offsets.get(path, 0))


def loads(doc: str, source: str) -> tuple[Any, Positions]:
    """Parse ``doc``; returns (value, Positions).  Raises ParseError with the position of a syntax error.
    NaN/Infinity literals are accepted (and then refused where a weight must be finite)."""
    pos = Positions(doc, source)

    def err(msg: str, at: int) -> ParseError:
        return ParseError(msg, doc, at, source)

    def value(i: int, path: tuple, depth: int) -> tuple[Any, int]:
        i = _skip_ws(doc, i)
        if depth > MAX_DEPTH:
            raise err(f"JSON nested deeper than {MAX_DEPTH} levels", i)
        pos.offsets[path] = i
        if i >= len(doc):
            raise err("unexpected end of JSON", i)
        ch = doc[i]
        if ch == "{":
            out: dict[str, Any] = {}
            i = _skip_ws(doc, i + 1)
            if doc.startswith("}", i):
                return out, i + 1
            while True:
                if not doc.startswith('"', i):
                    raise err("expected a string key", i)
                try:
                    key, i = scanstring(doc, i + 1)
                except json.JSONDecodeError as exc:
                    raise err(exc.msg, exc.pos) from None
                i = _skip_ws(doc, i)
                if not doc.startswith(":", i):
                    raise err("expected ':'", i)
                if key in out:
                    raise err(f"duplicate key {key!r}", i)
                out[key], i = value(i + 1, path + (key,), depth + 1)
                i = _skip_ws(doc, i)
                if doc.startswith(",", i):
                    i = _skip_ws(doc, i + 1)
                    continue
                if doc.startswith("}", i):
                    return out, i + 1
                raise err("expected ',' or '}'", i)
        if ch == "[":
            arr: list[Any] = []
            i = _skip_ws(doc, i + 1)
            if doc.startswith("]", i):
                return arr, i + 1
            while True:
                v, i = value(i, path + (len(arr),), depth + 1)
                arr.append(v)
                i = _skip_ws(doc, i)
                if doc.startswith(",", i):
                    i += 1
                    continue
                if doc.startswith("]", i):
                    return arr, i + 1
                raise err("expected ',' or ']'", i)
        if ch == '"':
            try:
                return scanstring(doc, i + 1)
            except json.JSONDecodeError as exc:
                raise err(exc.msg, exc.pos) from None
        m = _NUMBER.match(doc, i)
        if m:
            text = m.group()
            return (float(text) if any(c in text for c in ".eE") else int(text)), m.end()
        for lit, v in _LITERALS.items():
            if doc.startswith(lit, i):
                return v, i + len(lit)
        raise err(f"unexpected character {ch!r}", i)

    v, end = value(0, (), 0)
    end = _skip_ws(doc, end)
    if end != len(doc):
        raise err("extra data after the JSON value", end)
    return v, pos


def loads_lines(doc: str, source: str) -> tuple[list[Any], list[Positions], list[int]]:
    """JSON lines (one value per non-empty line): values, their Positions, and 1-based line numbers."""
    vals, poss, lines = [], [], []
    for k, ln in enumerate(doc.splitlines()):
        if not ln.strip():
            continue
        try:
            v, p = loads(ln, source)
        except ParseError as exc:
            raise ParseError(exc.msg, source=source, line=k + 1, col=exc.colno, snippet=ln) from None
        vals.append(v)
        poss.append(p)
        lines.append(k + 1)
    return vals, poss, lines
