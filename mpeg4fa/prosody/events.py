"""Prosodic events: the timed input of the visual-prosody generator, and its JSON file.

A :class:`Prosody` holds the events of one utterance (``accent``, ``boundary``, ``question_end``, ``pause``),
the phones they sit on (so that nods can span a number of phones) and the word starts (where blinks fall).

JSON layout (``format_events`` writes one event per line, ``parse_events`` reads it back)::

    {"format": "mpeg4fa-prosody", "version": 1, "duration": 2.31, "source": "...",
     "phones": [["h", 0.011, 0.062, 0], ["@", 0.062, 0.112, 0], ["oU", 0.219, 0.441, 1], ...],
     "words": [0.0, 0.78, ...],
     "events": [
      {"type": "accent", "time": 0.219, "end": 0.441, "strength": 1.0, "phone": 3},
      {"type": "pause", "time": 0.441, "end": 0.78},
      {"type": "boundary", "time": 0.441, "kind": "sentence"},
      {"type": "question_end", "time": 4.29, "end": 4.4}
     ]}

phones: ``[label, start s, end s, stress]`` with stress 0 (none / pause), 1 (primary), 2 (secondary);
a label beginning with ``_`` (or empty) is a pause.  Bad input raises
:class:`~mpeg4fa.errors.ParseError` with ``file:line:col``.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field

from .._io import atomic_open
from ..errors import ParseError

FORMAT = "mpeg4fa-prosody"
EVENT_TYPES = ("accent", "boundary", "question_end", "pause")
BOUNDARY_KINDS = ("comma", "clause", "sentence")
MAX_BYTES = 64 * 1024 * 1024
MAX_SECONDS = 86_400.0


@dataclass
class Event:
    """One prosodic event.

    type: one of :data:`EVENT_TYPES`; time, end: seconds (``end`` = ``time`` for instants: boundaries);
    strength: 0..1 (accents: 1 primary, 0.6 secondary, or the F0 prominence from audio); kind: boundary
    kind (:data:`BOUNDARY_KINDS`); phone: index into :attr:`Prosody.phones` of the accented vowel (or -1).
    """

    type: str
    time: float
    end: float = math.nan       # NaN (the default): an instant, ``end`` becomes ``time``
    strength: float = 1.0
    kind: str = ""
    phone: int = -1

    def __post_init__(self) -> None:
        if self.end is None or math.isnan(self.end):
            self.end = self.time

    def to_json(self) -> dict:
        d: dict = {"type": self.type, "time": round(self.time, 6)}
        if self.end != self.time:
            d["end"] = round(float(self.end), 6)
        if self.type == "accent":
            d["strength"] = round(self.strength, 4)
            if self.phone >= 0:
                d["phone"] = self.phone
        if self.kind:
            d["kind"] = self.kind
        return d


@dataclass
class Prosody:
    """The events of one utterance, in time order, with its phones and word starts.

    phones: list of (label, start s, end s, stress 0/1/2); words: word start times (s, ascending);
    duration: seconds of the utterance (≥ every time in it).
    """

    events: list[Event] = field(default_factory=list)
    phones: list[tuple[str, float, float, int]] = field(default_factory=list)
    words: list[float] = field(default_factory=list)
    duration: float = 0.0
    source: str = "<prosody>"

    def __post_init__(self) -> None:
        self.events.sort(key=lambda e: (e.time, EVENT_TYPES.index(e.type) if e.type in EVENT_TYPES else 9))
        ends = [e.end for e in self.events] + [p[2] for p in self.phones] + self.words
        self.duration = max([float(self.duration)] + [float(x) for x in ends if x is not None])

    def of_type(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.type == kind]

    def is_pause_phone(self, i: int) -> bool:
        lab = self.phones[i][0]
        return not lab or lab.startswith("_")

    def to_json(self) -> dict:
        return {"format": FORMAT, "version": 1, "duration": round(self.duration, 6), "source": self.source,
                "phones": [[p[0], round(p[1], 6), round(p[2], 6), int(p[3])] for p in self.phones],
                "words": [round(w, 6) for w in self.words], "events": [e.to_json() for e in self.events]}


def format_events(p: Prosody) -> str:
    """The JSON text of ``p`` (one event per line)."""
    d = p.to_json()
    head = {k: v for k, v in d.items() if k not in ("phones", "words", "events")}
    parts = ["{" + json.dumps(head, ensure_ascii=False)[1:-1] + ","]
    parts.append(' "phones": [' + ", ".join(json.dumps(x, ensure_ascii=False) for x in d["phones"]) + "],")
    parts.append(' "words": ' + json.dumps(d["words"]) + ",")
    ev = [json.dumps(e, ensure_ascii=False) for e in d["events"]]
    parts.append(' "events": [' + (("\n  " + ",\n  ".join(ev) + "\n ") if ev else "") + "]}")
    return "\n".join(parts) + "\n"


def write_events(p: Prosody, path: str | os.PathLike) -> None:
    """Write ``p`` as JSON, atomically."""
    with atomic_open(path) as f:
        f.write(format_events(p))


def read_events(path: str | os.PathLike) -> Prosody:
    """Read a prosody events file (ParseError with position on bad input)."""
    src = os.fspath(path)
    try:
        with open(src, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ParseError(f"cannot read: {exc.strerror or exc}", source=src) from None
    if len(data) > MAX_BYTES:
        raise ParseError(f"file is larger than {MAX_BYTES} bytes", source=src, line=1, col=1)
    try:
        doc = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParseError(f"not UTF-8 text ({exc.reason})", source=src, byte_offset=exc.start) from None
    return parse_events(doc, src)


def _items(doc: str, key: str, source: str) -> list[int]:
    """Character offsets of the elements of the top-level array ``key`` (for error positions)."""
    m = re.search(r'"%s"\s*:\s*\[' % re.escape(key), doc)
    if not m:
        return []
    dec = json.JSONDecoder()
    ws = re.compile(r"[ \t\r\n]*")

    def skip(i: int) -> int:
        w = ws.match(doc, i)
        return w.end() if w else i

    pos = skip(m.end())
    out: list[int] = []
    while pos < len(doc) and doc[pos] != "]":
        try:
            _, end = dec.raw_decode(doc, pos)
        except json.JSONDecodeError:
            break
        out.append(pos)
        pos = skip(end)
        if pos < len(doc) and doc[pos] == ",":
            pos = skip(pos + 1)
    return out


def _num(v, what: str, doc: str, pos: int, source: str, lo: float = 0.0, hi: float = MAX_SECONDS) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParseError(f"{what}: expected a number, found {json.dumps(v)[:40]}", doc, pos, source)
    x = float(v)
    if not math.isfinite(x):
        raise ParseError(f"{what}: {x!r} is not a finite number", doc, pos, source)
    if not lo <= x <= hi:
        raise ParseError(f"{what}: {x:g} is outside {lo:g}..{hi:g}", doc, pos, source)
    return x


def parse_events(doc: str, source: str = "<events>") -> Prosody:
    """Parse the JSON text of a prosody events file (see the module docstring)."""
    try:
        d = json.loads(doc, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise ParseError(f"invalid JSON: {exc.msg}", doc, exc.pos, source) from None
    except RecursionError:
        raise ParseError("JSON nested too deeply", source=source, line=1, col=1) from None
    if not isinstance(d, dict):
        raise ParseError("expected a JSON object with \"events\"", doc, 0, source)
    if d.get("format", FORMAT) != FORMAT:
        raise ParseError(f"format {d.get('format')!r} is not {FORMAT!r}", doc, doc.find('"format"'), source)
    if not isinstance(d.get("events"), list):
        raise ParseError('missing "events" array', doc, max(doc.find('"events"'), 0), source)
    for key in ("phones", "words"):
        if key in d and not isinstance(d[key], list):
            raise ParseError(f'"{key}" must be an array', doc, doc.find(f'"{key}"'), source)
    dur = _num(d.get("duration", 0.0), "duration", doc, max(doc.find('"duration"'), 0), source)

    phones: list[tuple[str, float, float, int]] = []
    pp = _items(doc, "phones", source)
    last = 0.0
    for i, ph in enumerate(d.get("phones", [])):
        pos = pp[i] if i < len(pp) else 0
        if not (isinstance(ph, list) and len(ph) in (3, 4) and isinstance(ph[0], str)):
            raise ParseError("a phone is [label, start, end, stress]", doc, pos, source)
        s = _num(ph[1], "phone start", doc, pos, source)
        e = _num(ph[2], "phone end", doc, pos, source)
        st = ph[3] if len(ph) == 4 else 0
        if st not in (0, 1, 2) or isinstance(st, bool):
            raise ParseError(f"phone stress must be 0, 1 or 2, found {json.dumps(st)[:20]}", doc, pos, source)
        if e < s or s < last - 1e-6:
            raise ParseError(f"phone {ph[0]!r} {s:g}-{e:g} s is reversed or overlaps the one before", doc, pos,
                             source)
        last = e
        phones.append((ph[0], s, e, int(st)))

    wp = _items(doc, "words", source)
    words = [_num(w, "word start", doc, wp[i] if i < len(wp) else 0, source) for i, w in enumerate(d.get("words", []))]

    events: list[Event] = []
    ep = _items(doc, "events", source)
    for i, ev in enumerate(d["events"]):
        pos = ep[i] if i < len(ep) else 0
        if not isinstance(ev, dict):
            raise ParseError("an event is a JSON object", doc, pos, source)
        typ = ev.get("type")
        if typ not in EVENT_TYPES:
            raise ParseError(f"event type {json.dumps(typ)[:40]} is not one of {', '.join(EVENT_TYPES)}", doc,
                             pos, source)
        if "time" not in ev:
            raise ParseError(f"{typ} event without \"time\"", doc, pos, source)
        t = _num(ev["time"], f"{typ} time", doc, pos, source)
        end = _num(ev.get("end", t), f"{typ} end", doc, pos, source)
        if end < t:
            raise ParseError(f"{typ} end {end:g} s is before its time {t:g} s", doc, pos, source)
        strength = _num(ev.get("strength", 1.0), "accent strength", doc, pos, source, 0.0, 1.0)
        kind = ev.get("kind", "")
        if typ == "boundary" and kind not in BOUNDARY_KINDS:
            raise ParseError(f"boundary kind {json.dumps(kind)[:30]} is not one of {', '.join(BOUNDARY_KINDS)}",
                             doc, pos, source)
        phone = ev.get("phone", -1)
        if isinstance(phone, bool) or not isinstance(phone, int) or not -1 <= phone < max(len(phones), 1) \
                or (phone >= 0 and not phones):
            raise ParseError(f"phone index {json.dumps(phone)[:20]} is not one of the {len(phones)} phones",
                             doc, pos, source)
        events.append(Event(typ, t, end, strength, str(kind) if typ == "boundary" else "", phone))
    return Prosody(events, phones, sorted(words), dur, source)
