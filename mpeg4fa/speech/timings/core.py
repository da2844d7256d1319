"""The :class:`Timings` container, its limits, the text helpers every format reader shares, and the
:class:`TimingFormat` record that a format module fills in for the registry (:mod:`.registry`)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from ...errors import LimitError, ParseError

MAX_BYTES = 64 * 1024 * 1024
MAX_SEGMENTS = 2_000_000
#: longest accepted timing (24 h): beyond it a time is refused (LimitError) rather than a huge stream made
MAX_SECONDS = 86_400.0
#: duration given to the last event of event-only formats (Polly, Azure, espeak without an end event)
LAST_EVENT_S = 0.08
TIME_TOLERANCE = 1e-6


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
# helpers shared by the format modules
def decode_text(data: bytes, source: str) -> str:
    """A timing file's bytes as text: UTF-16 with a BOM, else UTF-8 (BOM dropped); at most MAX_BYTES."""
    if len(data) > MAX_BYTES:
        raise LimitError(f"file is {len(data)} bytes; the limit is {MAX_BYTES}", source=source, byte_offset=0)
    try:
        if data.startswith((b"\xff\xfe", b"\xfe\xff")):
            return data.decode("utf-16")
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParseError(f"not valid text ({exc.reason})", source=source, byte_offset=exc.start) from None


def number(tok: str, doc: str, pos: int, source: str, what: str) -> float:
    """``tok`` (found at character ``pos`` of ``doc``) as a finite float; a positioned ParseError naming
    ``what`` otherwise."""
    try:
        x = float(tok)
    except ValueError:
        raise ParseError(f"expected {what} (a number), found {tok!r}", doc, pos, source) from None
    if not math.isfinite(x):
        raise ParseError(f"{what} {tok!r} is not finite", doc, pos, source)
    return x


_EOL = re.compile(r"\r\n|\r|\n")


def lines(doc: str) -> Iterator[tuple[int, str]]:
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


def tokens(text: str, base: int) -> Iterator[tuple[int, str]]:
    """(offset in the document, token) of the whitespace-separated tokens of ``text``, which starts at
    document offset ``base``."""
    for m in re.finditer(r"\S+", text):
        yield base + m.start(), m.group(0)


def finish(labels: list[str], starts: list[float], ends: list[float], poss: list[int], doc: str, source: str,
           alphabet: str, **kw: Any) -> Timings:
    """The checked :class:`Timings` of parallel lists (``poss``: each label's character offset in ``doc``,
    turned into 1-based (line, col)); ``kw`` goes to the constructor (bookmarks, words, duration)."""
    if len(labels) > MAX_SEGMENTS:
        raise LimitError(f"more than {MAX_SEGMENTS} segments", source=source, line=1, col=1)
    line_starts = np.array([0] + [m.end() for m in _EOL.finditer(doc)], np.int64)
    pa = np.asarray(poss, np.int64)
    ln = np.searchsorted(line_starts, pa, "right")
    cols = pa - line_starts[np.maximum(ln - 1, 0)] + 1
    positions = list(zip(ln.tolist(), cols.tolist()))
    return Timings(labels, np.array(starts, np.float64), np.array(ends, np.float64), alphabet=alphabet,
                   source=source, positions=positions, **kw).check()


def is_num(tok: str) -> bool:
    """Whether ``tok`` reads as a float."""
    try:
        float(tok)
        return True
    except ValueError:
        return False


def is_json(head: str, ext: str) -> bool:
    """Whether a document is JSON for format detection: a ``.json`` suffix or a ``[``/``{`` start."""
    return ext == ".json" or head.startswith(("[", "{"))


@dataclass(frozen=True)
class TimingFormat:
    """One timing format of the registry.

    name: the ``format=`` value; description: one line for listings; alphabet: the default alphabet of its
    labels; suffixes: lower-case file suffixes that select it outright (``.pho``); parse(doc, source,
    **options) -> Timings (labels in the format's default alphabet); options: the keyword options ``parse``
    takes beyond ``doc``/``source`` (``tier`` for TextGrid; :func:`~.registry.parse_timings` passes only
    these); sniff(head, ext) -> score: how surely the first 4000 characters ``head`` (left-stripped) of a file
    with suffix ``ext`` are in this format (0 = not at all; detection picks the highest score, the first
    registered on a tie); write(timings) -> str: the writer, or None for read-only formats.
    """

    name: str
    description: str
    alphabet: str
    parse: Callable[..., Timings]
    sniff: Callable[[str, str], int]
    suffixes: tuple[str, ...] = ()
    options: tuple[str, ...] = ()
    write: Callable[[Timings], str] | None = field(default=None)
