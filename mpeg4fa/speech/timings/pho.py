"""MBROLA ``.pho``: ``phoneme duration_ms [pos% pitch_hz]...``; ``;`` comments; SAMPA labels."""

from __future__ import annotations

from ...errors import ParseError
from .core import TIME_TOLERANCE, Timings, TimingFormat, finish, lines, number, tokens


def parse_pho(doc: str, source: str = "<pho>", alphabet: str = "sampa") -> Timings:
    """MBROLA ``.pho``: ``phoneme duration_ms [position_percent pitch_hz]...``; ``;`` starts a comment."""
    labels, starts, ends, poss = [], [], [], []
    t = 0.0
    for base, text in lines(doc):
        cut = text.find(";")
        body = text if cut < 0 else text[:cut]
        toks = list(tokens(body, base))
        if not toks:
            continue
        if len(toks) < 2:
            raise ParseError("expected 'phoneme duration_ms [position pitch]...'", doc,
                             toks[0][0] + len(toks[0][1]), source)
        dur = number(toks[1][1], doc, toks[1][0], source, "duration in ms")
        if dur < 0:
            raise ParseError(f"duration {toks[1][1]} ms is negative", doc, toks[1][0], source)
        rest = toks[2:]
        if len(rest) % 2:
            raise ParseError("pitch points come in pairs 'position pitch'; this one has no pitch", doc,
                             rest[-1][0] + len(rest[-1][1]), source)
        for k in range(0, len(rest), 2):
            p = number(rest[k][1], doc, rest[k][0], source, "pitch position (%)")
            if not 0 <= p <= 100:
                raise ParseError(f"pitch position {rest[k][1]} is outside 0..100 %", doc, rest[k][0], source)
            f = number(rest[k + 1][1], doc, rest[k + 1][0], source, "pitch (Hz)")
            if f < 0:
                raise ParseError(f"pitch {rest[k + 1][1]} Hz is negative", doc, rest[k + 1][0], source)
        labels.append(toks[0][1])
        starts.append(t)
        t += dur / 1000.0
        ends.append(t)
        poss.append(toks[0][0])
    return finish(labels, starts, ends, poss, doc, source, alphabet)


def format_pho(t: Timings) -> str:
    """MBROLA ``.pho`` (durations in ms; gaps become ``_`` pauses)."""
    out, cur = [], 0.0
    for lab, s, e in zip(t.labels, t.start, t.end):
        if s > cur + TIME_TOLERANCE:
            out.append(f"_ {float(s - cur) * 1000.0!r}\n")
        out.append(f"{lab} {float(e - s) * 1000.0!r}\n")
        cur = float(e)
    return "".join(out)



FORMAT = TimingFormat("pho", "MBROLA: 'phoneme duration_ms [pos% pitch_hz]...'; ; comments", "sampa",
                      lambda doc, source: parse_pho(doc, source), lambda head, ext: 0, suffixes=(".pho",),
                      write=format_pho)
