"""What the JSON event formats (espeak, Polly, Azure) share: the items of a JSON array or of JSON lines with
their offsets, typed field access with positioned errors, and events that last until the next one."""

from __future__ import annotations

import json
import math
import re
from typing import Any

from ...errors import ParseError
from .core import LAST_EVENT_S, Timings, finish


def _skip(ws: re.Pattern[str], doc: str, pos: int) -> int:
    """Index of the first character at or after ``pos`` that ``ws`` (zero or more blanks) does not take."""
    m = ws.match(doc, pos)
    return m.end() if m else pos


def json_items(doc: str, source: str) -> list[tuple[Any, int]]:
    """Objects of a JSON array, or of JSON lines, with their character offsets."""
    dec = json.JSONDecoder()
    ws = re.compile(r"[ \t\r\n]*")
    pos = _skip(ws, doc, 0)
    items: list[tuple[Any, int]] = []

    def decode(p: int):
        try:
            return dec.raw_decode(doc, p)
        except json.JSONDecodeError as exc:
            raise ParseError(f"invalid JSON: {exc.msg}", doc, exc.pos, source) from None

    if pos < len(doc) and doc[pos] == "[":
        pos = _skip(ws, doc, pos + 1)
        if pos < len(doc) and doc[pos] == "]":
            return items
        while True:
            obj, end = decode(pos)
            items.append((obj, pos))
            pos = _skip(ws, doc, end)
            if pos < len(doc) and doc[pos] == ",":
                pos = _skip(ws, doc, pos + 1)
                continue
            if pos < len(doc) and doc[pos] == "]":
                pos = _skip(ws, doc, pos + 1)
                break
            raise ParseError("expected ',' or ']' in the JSON array", doc, pos, source)
        if pos != len(doc):
            raise ParseError("unexpected data after the JSON array", doc, pos, source)
        return items
    while pos < len(doc):  # JSON lines
        obj, end = decode(pos)
        items.append((obj, pos))
        pos = _skip(ws, doc, end)
    return items


def field(obj: object, keys: tuple[str, ...], doc: str, pos: int, source: str, what: str, kind=float):
    if not isinstance(obj, dict):
        raise ParseError(f"expected a JSON object with {what}", doc, pos, source)
    for k in keys:
        if k in obj:
            v = obj[k]
            if kind is float:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ParseError(f"{k} = {v!r} is not a finite number", doc, pos, source)
                return float(v)
            if not isinstance(v, kind):
                raise ParseError(f"{k} = {v!r} has the wrong type", doc, pos, source)
            return v
    raise ParseError(f"missing {what} (key {' or '.join(keys)})", doc, pos, source)


def events_to_timings(ev: list[tuple[str, float, int]], doc, source, alphabet, end_time, **kw) -> Timings:
    """(label, time, pos) events, each lasting to the next (the last to ``end_time`` or +LAST_EVENT_S)."""
    labels, starts, ends, poss = [], [], [], []
    for k, (lab, t, p) in enumerate(ev):
        nxt_t = ev[k + 1][1] if k + 1 < len(ev) else (end_time if end_time is not None else t + LAST_EVENT_S)
        if k + 1 < len(ev) and nxt_t < t:
            raise ParseError(f"event time {nxt_t:g} s goes back in time (previous {t:g} s)", doc, ev[k + 1][2],
                             source)
        labels.append(lab)
        starts.append(t)
        ends.append(max(nxt_t, t))
        poss.append(p)
    return finish(labels, starts, ends, poss, doc, source, alphabet, **kw)


