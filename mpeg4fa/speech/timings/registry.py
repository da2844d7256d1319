"""The timing-format registry: one table (name -> :class:`~.core.TimingFormat`) from which
:func:`parse_timings` dispatches, :func:`detect_format` guesses a file's format and listings (the CLI's
choices, the docs) read the names.  A format is one module (``plain``, ``pho``, ...) exposing ``FORMAT``;
:func:`register_timing_format` adds one more.
"""

from __future__ import annotations

import os

from ...errors import ParseError, UnsupportedError
from . import azure, espeak, pho, plain, polly, textgrid
from .core import MAX_BYTES, Timings, TimingFormat, decode_text

#: The registry, in listing order (also the tie-break order of detection).
FORMATS: dict[str, TimingFormat] = {}


def register_timing_format(fmt: TimingFormat) -> None:
    """Add (or replace) a timing format in the registry."""
    FORMATS[fmt.name] = fmt


for _module in (plain, pho, textgrid, espeak, polly, azure):
    register_timing_format(_module.FORMAT)


def timing_format(name: str) -> TimingFormat:
    """The registry entry ``name``; ValueError naming the known formats when there is none."""
    try:
        return FORMATS[name]
    except KeyError:
        raise ValueError(f"unknown timing format {name!r}; expected auto or one of {', '.join(FORMATS)}") from None


def detect_format(path: str, doc: str) -> str:
    """Format by suffix (a format's ``suffixes``), else by content: the format whose ``sniff`` scores the
    document's first 4000 characters highest (the first registered on a tie; plain for unclaimed text,
    espeak for unclaimed JSON)."""
    ext = os.path.splitext(path)[1].lower()
    for fmt in FORMATS.values():
        if ext in fmt.suffixes:
            return fmt.name
    head = doc.lstrip()[:4000]
    best, score = next(iter(FORMATS)), 0
    for fmt in FORMATS.values():
        s = fmt.sniff(head, ext)
        if s > score:
            best, score = fmt.name, s
    return best


def parse_timings(doc: str, source: str = "<timings>", format: str = "auto", alphabet: str | None = None,
                  tier: str | None = None) -> Timings:
    """Parse timing text in ``format`` (a name in :data:`FORMATS` or ``"auto"``).  ``alphabet`` overrides
    the format's own; ``tier`` goes to the formats that take it (TextGrid) and is ignored by the others."""
    fmt = timing_format(detect_format(source, doc) if format == "auto" else format)
    options = {"tier": tier}
    t = fmt.parse(doc, source, **{k: options[k] for k in fmt.options if k in options})
    if alphabet:
        t.alphabet = alphabet
    return t


def read_timings(path: str | os.PathLike, format: str = "auto", alphabet: str | None = None,
                 tier: str | None = None) -> Timings:
    """Read a timing file (UTF-8, or UTF-16 with a BOM; at most ``MAX_BYTES``).  ``alphabet`` overrides the
    format's default."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ParseError(f"cannot read: {exc.strerror or exc}", source=p) from None
    return parse_timings(decode_text(data, p), p, format, alphabet, tier)


def format_timings(t: Timings, format: str) -> str:
    """``t`` as text in ``format`` (a registered format with a writer: plain, pho, textgrid)."""
    fmt = timing_format(format)
    if fmt.write is None:
        writable = ", ".join(n for n, f in FORMATS.items() if f.write is not None)
        raise UnsupportedError(f"timing format {format!r} is read-only (writers: {writable})")
    return fmt.write(t)
