"""Phoneme timings: the :class:`Timings` container and the text formats that carry it.

Readers (all return :class:`Timings`; every bad input raises :class:`~mpeg4fa.errors.ParseError` with
``file:line:col``):

========================  ===========================================================  ============
format                    layout                                                       alphabet
========================  ===========================================================  ============
``plain``                 ``phoneme start end`` per line, seconds; ``#``/``//`` comments  auto
``pho``                   MBROLA: ``phoneme duration_ms [pos% pitch_hz]...``; ``;`` comments  sampa
``textgrid``              Praat TextGrid (long or short text form, UTF-8/UTF-16), a      auto
                          phone tier (Montreal Forced Aligner's ``phones``)
``espeak``                espeak-ng event list (JSON array, ``shared/tools``' recorder)  espeak
``polly``                 Amazon Polly speech marks (JSON lines or array; visemes)      polly
``azure``                 Azure viseme events ``[{"VisemeId": n, "AudioOffset": ticks}]``  azure
========================  ===========================================================  ============

Polly and Azure carry visemes, not phonemes: each viseme is read as a representative phoneme (tables
below) and lasts until the next event; the last lasts ``LAST_EVENT_S``.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import LimitError, ParseError

MAX_BYTES = 64 * 1024 * 1024
MAX_SEGMENTS = 2_000_000
#: longest accepted timing (24 h): beyond it a time is refused (LimitError) rather than a huge stream made
MAX_SECONDS = 86_400.0
#: duration given to the last event of event-only formats (Polly, Azure, espeak without an end event)
LAST_EVENT_S = 0.08
TIME_TOLERANCE = 1e-6

#: Amazon Polly viseme -> representative IPA phoneme
POLLY_VISEMES = {"p": "p", "t": "t", "S": "ʃ", "T": "θ", "f": "f", "k": "k", "i": "i", "r": "ɹ", "s": "s",
                 "u": "u", "@": "ə", "a": "ɑ", "e": "ɛ", "E": "ɚ", "o": "oʊ", "O": "ɔ", "sil": "_"}
#: Azure viseme id 0..21 -> representative IPA phoneme (Azure's viseme-to-IPA table)
AZURE_VISEMES = ("_", "ʌ", "ɑ", "ɔ", "ɛ", "ɚ", "i", "u", "o", "aʊ", "ɔɪ", "aɪ", "h", "ɹ", "l", "s", "ʃ",
                 "ð", "f", "t", "k", "p")


@dataclass
class Bookmark:
    """A named instant (SSML mark, emoticon, Polly ``ssml`` mark): ``time`` in seconds."""

    time: float
    name: str


@dataclass(eq=False)
class Timings:
    """Timed phonemes.

    labels: N names as written in the source; start, end: (N,) float64 seconds, start <= end, intervals
    in order and not overlapping (gaps allowed; they are pauses).  alphabet: the alphabet of ``labels``
    (``ipa``, ``espeak``, ``sampa``, ``arpabet`` or ``auto``).  positions: (line, col) of each label in the
    source (None when made in code).  bookmarks: named instants; words: (time, text) of word starts.
    duration: end of the audio in seconds (>= last end).
    """

    labels: list[str]
    start: np.ndarray
    end: np.ndarray
    alphabet: str = "auto"
    source: str = "<timings>"
    positions: list[tuple[int, int]] | None = None
    bookmarks: list[Bookmark] = field(default_factory=list)
    words: list[tuple[float, str]] = field(default_factory=list)
    duration: float = 0.0

    def __post_init__(self) -> None:
        self.start = np.asarray(self.start, np.float64).reshape(-1)
        self.end = np.asarray(self.end, np.float64).reshape(-1)
        if not (len(self.labels) == self.start.size == self.end.size):
            raise ValueError("labels, start and end must have the same length")
        if self.end.size:
            self.duration = max(float(self.duration), float(self.end[-1]))

    def __len__(self) -> int:
        return len(self.labels)

    def position(self, i: int) -> tuple[int | None, int | None]:
        return self.positions[i] if self.positions else (None, None)

    def error(self, i: int, msg: str) -> ParseError:
        line, col = self.position(i)
        return ParseError(msg, source=self.source, line=line, col=col)

    def check(self) -> Timings:
        """Refuse non-finite, negative, reversed or overlapping intervals (positioned ParseError)."""
        s, e = self.start, self.end
        bad = ~(np.isfinite(s) & np.isfinite(e))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise self.error(i, f"time of {self.labels[i]!r} is not finite")
        if not math.isfinite(self.duration):
            raise ParseError(f"duration {self.duration!r} is not finite", source=self.source)
        big = (e > MAX_SECONDS) | (s > MAX_SECONDS)
        if big.any() or self.duration > MAX_SECONDS:
            i = int(np.flatnonzero(big)[0]) if big.any() else len(self) - 1
            line, col = self.position(i) if i >= 0 else (None, None)
            raise LimitError(f"time {max(float(e[i]) if i >= 0 else 0.0, self.duration):g} s is beyond the "
                             f"limit of {MAX_SECONDS:g} s", source=self.source, line=line, col=col)
        if (s < 0).any():
            i = int(np.flatnonzero(s < 0)[0])
            raise self.error(i, f"start {s[i]:g} s of {self.labels[i]!r} is negative")
        rev = e < s - TIME_TOLERANCE
        if rev.any():
            i = int(np.flatnonzero(rev)[0])
            raise self.error(i, f"end {e[i]:g} s of {self.labels[i]!r} is before its start {s[i]:g} s")
        if s.size > 1:
            ov = s[1:] < e[:-1] - TIME_TOLERANCE
            if ov.any():
                i = int(np.flatnonzero(ov)[0]) + 1
                raise self.error(i, f"{self.labels[i]!r} starts at {s[i]:g} s, before the previous phoneme "
                                    f"{self.labels[i - 1]!r} ends ({e[i - 1]:g} s); intervals must not overlap")
        return self


# ------------------------------------------------------------------------------------------------------------
# helpers
def _decode(data: bytes, source: str) -> str:
    if len(data) > MAX_BYTES:
        raise LimitError(f"file is {len(data)} bytes; the limit is {MAX_BYTES}", source=source, byte_offset=0)
    try:
        if data.startswith((b"\xff\xfe", b"\xfe\xff")):
            return data.decode("utf-16")
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParseError(f"not valid text ({exc.reason})", source=source, byte_offset=exc.start) from None


def _number(tok: str, doc: str, pos: int, source: str, what: str) -> float:
    try:
        x = float(tok)
    except ValueError:
        raise ParseError(f"expected {what} (a number), found {tok!r}", doc, pos, source) from None
    if not math.isfinite(x):
        raise ParseError(f"{what} {tok!r} is not finite", doc, pos, source)
    return x


_EOL = re.compile(r"\r\n|\r|\n")


def _lines(doc: str):
    """(line_start_offset, line_text) for every line (LF, CRLF or CR)."""
    pos, n = 0, len(doc)
    while pos <= n:
        m = _EOL.search(doc, pos)
        if m is None:
            if pos < n:
                yield pos, doc[pos:]
            return
        yield pos, doc[pos:m.start()]
        pos = m.end()


def _tokens(text: str, base: int):
    for m in re.finditer(r"\S+", text):
        yield base + m.start(), m.group(0)


def _finish(labels, starts, ends, poss, doc, source, alphabet, **kw) -> Timings:
    if len(labels) > MAX_SEGMENTS:
        raise LimitError(f"more than {MAX_SEGMENTS} segments", source=source, line=1, col=1)
    line_starts = np.array([0] + [m.end() for m in _EOL.finditer(doc)], np.int64)
    pa = np.asarray(poss, np.int64)
    ln = np.searchsorted(line_starts, pa, "right")
    cols = pa - line_starts[np.maximum(ln - 1, 0)] + 1
    positions = list(zip(ln.tolist(), cols.tolist()))
    return Timings(labels, np.array(starts, np.float64), np.array(ends, np.float64), alphabet=alphabet,
                   source=source, positions=positions, **kw).check()


# ------------------------------------------------------------------------------------------------------------
# plain "phoneme start end"
def parse_plain(doc: str, source: str = "<plain>", alphabet: str = "auto") -> Timings:
    """``phoneme start end`` per line (seconds).  Blank lines and lines starting with ``#`` or ``//`` that
    are not themselves three-field records are comments."""
    labels, starts, ends, poss = [], [], [], []
    for base, text in _lines(doc):
        toks = list(_tokens(text, base))
        if not toks:
            continue
        first = toks[0][1]
        if first.startswith(("#", "//")) and not (len(toks) == 3 and _is_num(toks[1][1]) and _is_num(toks[2][1])):
            continue
        if len(toks) < 3:
            raise ParseError(f"expected 'phoneme start end', found {len(toks)} field(s)", doc,
                             toks[-1][0] + len(toks[-1][1]), source)
        if len(toks) > 3:
            raise ParseError(f"unexpected 4th field {toks[3][1]!r}; expected 'phoneme start end'", doc,
                             toks[3][0], source)
        s = _number(toks[1][1], doc, toks[1][0], source, "start time")
        e = _number(toks[2][1], doc, toks[2][0], source, "end time")
        labels.append(first)
        starts.append(s)
        ends.append(e)
        poss.append(toks[0][0])
    return _finish(labels, starts, ends, poss, doc, source, alphabet)


def _is_num(tok: str) -> bool:
    try:
        float(tok)
        return True
    except ValueError:
        return False


def format_plain(t: Timings) -> str:
    """The plain format (round-trips through :func:`parse_plain`; times written with repr precision)."""
    return "".join(f"{lab} {float(s)!r} {float(e)!r}\n" for lab, s, e in zip(t.labels, t.start, t.end))


# ------------------------------------------------------------------------------------------------------------
# MBROLA .pho
def parse_pho(doc: str, source: str = "<pho>", alphabet: str = "sampa") -> Timings:
    """MBROLA ``.pho``: ``phoneme duration_ms [position_percent pitch_hz]...``; ``;`` starts a comment."""
    labels, starts, ends, poss = [], [], [], []
    t = 0.0
    for base, text in _lines(doc):
        cut = text.find(";")
        body = text if cut < 0 else text[:cut]
        toks = list(_tokens(body, base))
        if not toks:
            continue
        if len(toks) < 2:
            raise ParseError("expected 'phoneme duration_ms [position pitch]...'", doc,
                             toks[0][0] + len(toks[0][1]), source)
        dur = _number(toks[1][1], doc, toks[1][0], source, "duration in ms")
        if dur < 0:
            raise ParseError(f"duration {toks[1][1]} ms is negative", doc, toks[1][0], source)
        rest = toks[2:]
        if len(rest) % 2:
            raise ParseError("pitch points come in pairs 'position pitch'; this one has no pitch", doc,
                             rest[-1][0] + len(rest[-1][1]), source)
        for k in range(0, len(rest), 2):
            p = _number(rest[k][1], doc, rest[k][0], source, "pitch position (%)")
            if not 0 <= p <= 100:
                raise ParseError(f"pitch position {rest[k][1]} is outside 0..100 %", doc, rest[k][0], source)
            f = _number(rest[k + 1][1], doc, rest[k + 1][0], source, "pitch (Hz)")
            if f < 0:
                raise ParseError(f"pitch {rest[k + 1][1]} Hz is negative", doc, rest[k + 1][0], source)
        labels.append(toks[0][1])
        starts.append(t)
        t += dur / 1000.0
        ends.append(t)
        poss.append(toks[0][0])
    return _finish(labels, starts, ends, poss, doc, source, alphabet)


def format_pho(t: Timings) -> str:
    """MBROLA ``.pho`` (durations in ms; gaps become ``_`` pauses)."""
    out, cur = [], 0.0
    for lab, s, e in zip(t.labels, t.start, t.end):
        if s > cur + TIME_TOLERANCE:
            out.append(f"_ {float(s - cur) * 1000.0!r}\n")
        out.append(f"{lab} {float(e - s) * 1000.0!r}\n")
        cur = float(e)
    return "".join(out)


# ------------------------------------------------------------------------------------------------------------
# Praat TextGrid
_TG_TOKEN = re.compile(r'"(?:[^"]|"")*"|<exists>|<absent>|\[[^\]\n]*\]|[^\s=:\[\]"]+|[=:]|\S')


def parse_textgrid(doc: str, source: str = "<TextGrid>", alphabet: str = "auto", tier: str | None = None) -> Timings:
    """A Praat TextGrid in long or short text form.  ``tier``: name of the phone tier; by default the tier
    named ``phones``/``phone``/``phonemes``/``segments`` (any case), else the only interval tier."""
    toks: list[tuple[int, str]] = []
    after_eq = False
    for m in _TG_TOKEN.finditer(doc):
        tok = m.group(0)
        if tok == "=":
            after_eq = True
            continue
        was_value, after_eq = after_eq, False
        if tok == ":" or tok.startswith("[") or tok in ("<exists>", "<absent>"):
            continue
        if tok.startswith('"'):
            if len(tok) < 2 or not tok.endswith('"'):
                raise ParseError("unterminated string", doc, m.start(), source)
            toks.append((m.start(), tok))
        elif _is_num(tok) or was_value:
            toks.append((m.start(), tok))  # a bare word after '=' is a (bad) value: keep it to report it
        # other bare words (File, type, xmin, item, intervals, size, ...) are labels of the long form
    idx = [0]

    def nxt(kind: str, what: str):
        i = idx[0]
        if i >= len(toks):
            raise ParseError(f"unexpected end of file; expected {what}", doc, len(doc), source)
        pos, tok = toks[i]
        idx[0] += 1
        if kind == "str":
            if not tok.startswith('"'):
                raise ParseError(f"expected {what} (a quoted string), found {tok!r}", doc, pos, source)
            return pos, tok[1:-1].replace('""', '"')
        if tok.startswith('"'):
            raise ParseError(f"expected {what} (a number), found {tok}", doc, pos, source)
        return pos, _number(tok, doc, pos, source, what)

    pos, ftype = nxt("str", "'ooTextFile'")
    if ftype != "ooTextFile":
        raise ParseError(f"not a Praat text file (File type {ftype!r}, expected 'ooTextFile')", doc, pos, source)
    pos, oclass = nxt("str", "'TextGrid'")
    if oclass != "TextGrid":
        raise ParseError(f"object class {oclass!r} is not 'TextGrid'", doc, pos, source)
    nxt("num", "xmin")
    _, gx1 = nxt("num", "xmax")
    pos, ntiers = nxt("num", "number of tiers")
    if ntiers != int(ntiers) or ntiers < 0 or ntiers > 10000:
        raise ParseError(f"number of tiers {ntiers:g} is not a count", doc, pos, source)
    tiers = []
    for _ in range(int(ntiers)):
        cpos, tclass = nxt("str", "tier class")
        _, tname = nxt("str", "tier name")
        nxt("num", "tier xmin")
        nxt("num", "tier xmax")
        npos, n = nxt("num", "number of intervals")
        if n != int(n) or n < 0 or n > MAX_SEGMENTS:
            raise ParseError(f"count {n:g} is not a valid number of items", doc, npos, source)
        items = []
        for _ in range(int(n)):
            if tclass == "IntervalTier":
                _, a = nxt("num", "interval xmin")
                _, b = nxt("num", "interval xmax")
                lp, lab = nxt("str", "interval text")
                items.append((lab, a, b, lp))
            elif tclass == "TextTier":
                _, a = nxt("num", "point time")
                lp, lab = nxt("str", "point mark")
                items.append((lab, a, a, lp))
            else:
                raise ParseError(f"unknown tier class {tclass!r} (IntervalTier or TextTier)", doc, cpos, source)
        tiers.append((tclass, tname, items, cpos))
    ints = [t for t in tiers if t[0] == "IntervalTier"]
    if tier is not None:
        chosen = [t for t in ints if t[1] == tier]
        if not chosen:
            raise ParseError(f"no interval tier named {tier!r} (tiers: {', '.join(t[1] for t in tiers)})",
                             doc, 0, source)
    else:
        chosen = [t for t in ints if t[1].lower() in ("phones", "phone", "phonemes", "segments")]
        if not chosen and len(ints) == 1:
            chosen = ints
        if not chosen:
            raise ParseError("cannot tell the phone tier: name it with tier= (interval tiers: "
                             + (", ".join(repr(t[1]) for t in ints) or "none") + ")", doc, 0, source)
    labels, starts, ends, poss = [], [], [], []
    for lab, a, b, lp in chosen[0][2]:
        if lab.strip() == "":
            continue  # MFA leaves silences as empty intervals: gaps are pauses
        labels.append(lab.strip())
        starts.append(a)
        ends.append(b)
        poss.append(lp)
    words = []
    for t in ints:
        if t[1].lower() in ("words", "word"):
            words = [(a, lab) for lab, a, b, _ in t[2] if lab.strip()]
    return _finish(labels, starts, ends, poss, doc, source, alphabet, words=words, duration=gx1)


def format_textgrid(t: Timings, tier: str = "phones") -> str:
    """Long-form TextGrid with one interval tier (gaps become empty intervals)."""
    xmax = max(t.duration, float(t.end[-1]) if len(t) else 0.0)
    items, cur = [], 0.0
    for lab, s, e in zip(t.labels, t.start, t.end):
        if s > cur + TIME_TOLERANCE:
            items.append((cur, float(s), ""))
        items.append((float(s), float(e), lab))
        cur = float(e)
    if xmax > cur + TIME_TOLERANCE:
        items.append((cur, xmax, ""))
    out = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {xmax!r}",
           "tiers? <exists>", "size = 1", "item []:", "    item [1]:", '        class = "IntervalTier"',
           f'        name = "{tier}"', "        xmin = 0", f"        xmax = {xmax!r}",
           f"        intervals: size = {len(items)}"]
    for k, (a, b, lab) in enumerate(items, 1):
        out += [f"        intervals [{k}]:", f"            xmin = {a!r}", f"            xmax = {b!r}",
                '            text = "' + lab.replace('"', '""') + '"']
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------------------------------------------
# JSON event formats
def _json_items(doc: str, source: str) -> list[tuple[object, int]]:
    """Objects of a JSON array, or of JSON lines, with their character offsets."""
    dec = json.JSONDecoder()
    ws = re.compile(r"[ \t\r\n]*")
    pos = ws.match(doc, 0).end()
    items: list[tuple[object, int]] = []

    def decode(p: int):
        try:
            return dec.raw_decode(doc, p)
        except json.JSONDecodeError as exc:
            raise ParseError(f"invalid JSON: {exc.msg}", doc, exc.pos, source) from None

    if pos < len(doc) and doc[pos] == "[":
        pos = ws.match(doc, pos + 1).end()
        if pos < len(doc) and doc[pos] == "]":
            return items
        while True:
            obj, end = decode(pos)
            items.append((obj, pos))
            pos = ws.match(doc, end).end()
            if pos < len(doc) and doc[pos] == ",":
                pos = ws.match(doc, pos + 1).end()
                continue
            if pos < len(doc) and doc[pos] == "]":
                pos = ws.match(doc, pos + 1).end()
                break
            raise ParseError("expected ',' or ']' in the JSON array", doc, pos, source)
        if pos != len(doc):
            raise ParseError("unexpected data after the JSON array", doc, pos, source)
        return items
    while pos < len(doc):  # JSON lines
        obj, end = decode(pos)
        items.append((obj, pos))
        pos = ws.match(doc, end).end()
    return items


def _field(obj: object, keys: tuple[str, ...], doc: str, pos: int, source: str, what: str, kind=float):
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


def _events_to_timings(ev: list[tuple[str, float, int]], doc, source, alphabet, end_time, **kw) -> Timings:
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
    return _finish(labels, starts, ends, poss, doc, source, alphabet, **kw)


def parse_espeak_events(doc: str, source: str = "<espeak>") -> Timings:
    """espeak-ng synthesis events as JSON (``shared/tools/espeak_phoneme_events.py`` layout): phoneme
    events start phonemes that last until the next phoneme event; ``mark`` events become bookmarks and
    ``word`` events words.  Zero-length pauses (the final ``_``) are dropped."""
    ev, marks, words, last = [], [], [], None
    for obj, pos in _json_items(doc, source):
        etype = _field(obj, ("type",), doc, pos, source, "event type", str)
        t = _field(obj, ("audio_position_ms",), doc, pos, source, "audio position", float) / 1000.0
        if t < 0:
            raise ParseError(f"audio_position_ms {t * 1000:g} is negative", doc, pos, source)
        last = t if last is None else max(last, t)
        if etype == "phoneme":
            ph = _field(obj, ("phoneme",), doc, pos, source, "phoneme name", str)
            ev.append((ph, t, pos))
        elif etype == "mark":
            marks.append(Bookmark(t, str(obj.get("name") or "")))
        elif etype == "word":
            words.append((t, str(obj.get("text_position"))))
    return _espeak_timings(ev, doc, source, marks, words, last)


def _espeak_timings(ev, doc, source, marks, words, last) -> Timings:
    t = _events_to_timings(ev, doc, source, "espeak", last, bookmarks=marks, words=words,
                           duration=last or 0.0)
    keep = [i for i in range(len(t)) if not (t.end[i] - t.start[i] <= TIME_TOLERANCE and t.labels[i].startswith("_"))]
    if len(keep) != len(t):
        t = Timings([t.labels[i] for i in keep], t.start[keep], t.end[keep], t.alphabet, t.source,
                    [t.positions[i] for i in keep] if t.positions else None, t.bookmarks, t.words, t.duration)
    return t


def parse_polly(doc: str, source: str = "<polly>") -> Timings:
    """Amazon Polly speech marks (``{"time": ms, "type": "viseme", "value": "p"}``, JSON lines or an array).
    Visemes become representative phonemes (:data:`POLLY_VISEMES`), ``ssml`` marks bookmarks."""
    ev, marks, words = [], [], []
    for obj, pos in _json_items(doc, source):
        typ = _field(obj, ("type",), doc, pos, source, "mark type", str)
        t = _field(obj, ("time",), doc, pos, source, "time in ms", float) / 1000.0
        if t < 0:
            raise ParseError(f"time {t * 1000:g} ms is negative", doc, pos, source)
        val = obj.get("value")
        if typ == "viseme":
            if val not in POLLY_VISEMES:
                raise ParseError(f"unknown Polly viseme {val!r} (expected one of {' '.join(POLLY_VISEMES)})",
                                 doc, pos, source)
            ev.append((POLLY_VISEMES[val], t, pos))
        elif typ == "ssml":
            marks.append(Bookmark(t, str(val)))
        elif typ == "word":
            words.append((t, str(val)))
        elif typ != "sentence":
            raise ParseError(f"unknown speech-mark type {typ!r} (viseme, word, sentence, ssml)", doc, pos, source)
    return _events_to_timings(ev, doc, source, "ipa", None, bookmarks=marks, words=words)


def parse_azure(doc: str, source: str = "<azure>") -> Timings:
    """Azure viseme events: a JSON array (or ``{"visemes": [...]}``, or JSON lines) of objects with
    ``VisemeId``/``viseme_id`` (0..21) and ``AudioOffset``/``audio_offset`` in 100-ns ticks (or
    ``offset_ms``).  Ids become representative phonemes (:data:`AZURE_VISEMES`)."""
    items = _json_items(doc, source)
    if len(items) == 1 and isinstance(items[0][0], dict) and "visemes" in items[0][0]:
        inner = items[0][0]["visemes"]
        if not isinstance(inner, list):
            raise ParseError("'visemes' must be an array", doc, items[0][1], source)
        items = [(o, items[0][1]) for o in inner]
    ev = []
    for obj, pos in items:
        vid = _field(obj, ("VisemeId", "viseme_id", "visemeId"), doc, pos, source, "viseme id", float)
        if vid != int(vid) or not 0 <= vid < len(AZURE_VISEMES):
            raise ParseError(f"viseme id {vid:g} is outside 0..{len(AZURE_VISEMES) - 1}", doc, pos, source)
        if isinstance(obj, dict) and "offset_ms" in obj:
            t = _field(obj, ("offset_ms",), doc, pos, source, "offset", float) / 1000.0
        else:
            t = _field(obj, ("AudioOffset", "audio_offset", "audioOffset"), doc, pos, source,
                       "audio offset in ticks", float) * 1e-7
        if t < 0:
            raise ParseError(f"audio offset {t:g} s is negative", doc, pos, source)
        ev.append((AZURE_VISEMES[int(vid)], t, pos))
    return _events_to_timings(ev, doc, source, "ipa", None)


# ------------------------------------------------------------------------------------------------------------
FORMATS = ("plain", "pho", "textgrid", "espeak", "polly", "azure")


def detect_format(path: str, doc: str) -> str:
    """Format by extension, and for ``.json`` by the first object's keys."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".pho":
        return "pho"
    if ext == ".textgrid":
        return "textgrid"
    if ext in (".marks", ".jsonl"):
        return "polly"
    head = doc.lstrip()[:4000]
    if ext == ".json" or head.startswith(("[", "{")):
        if '"audio_position_ms"' in head:
            return "espeak"
        if re.search(r'"(VisemeId|viseme_id|visemeId|visemes)"', head):
            return "azure"
        if '"time"' in head:
            return "polly"
        return "espeak"
    if head.startswith("File type") or '"ooTextFile"' in head[:200]:
        return "textgrid"
    return "plain"


def parse_timings(doc: str, source: str = "<timings>", format: str = "auto", alphabet: str | None = None,
                  tier: str | None = None) -> Timings:
    """Parse timing text in ``format`` (one of :data:`FORMATS` or ``"auto"``)."""
    fmt = detect_format(source, doc) if format == "auto" else format
    if fmt == "plain":
        t = parse_plain(doc, source, alphabet or "auto")
    elif fmt == "pho":
        t = parse_pho(doc, source, alphabet or "sampa")
    elif fmt == "textgrid":
        t = parse_textgrid(doc, source, alphabet or "auto", tier=tier)
    elif fmt == "espeak":
        t = parse_espeak_events(doc, source)
    elif fmt == "polly":
        t = parse_polly(doc, source)
    elif fmt == "azure":
        t = parse_azure(doc, source)
    else:
        raise ValueError(f"unknown timing format {format!r}; expected auto or one of {', '.join(FORMATS)}")
    if alphabet and fmt in ("espeak", "polly", "azure"):
        t.alphabet = alphabet
    return t


def read_timings(path: str | os.PathLike, format: str = "auto", alphabet: str | None = None,
                 tier: str | None = None) -> Timings:
    """Read a timing file (see module docstring).  ``alphabet`` overrides the format's default."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ParseError(f"cannot read: {exc.strerror or exc}", source=p) from None
    return parse_timings(_decode(data, p), p, format, alphabet, tier)
