"""Plain timings: ``phoneme start end`` per line, in seconds; ``#``/``//`` comments; any alphabet (auto)."""

from __future__ import annotations

from ...errors import ParseError
from .core import Timings, TimingFormat, finish, is_json, is_num, lines, number, tokens


def parse_plain(doc: str, source: str = "<plain>", alphabet: str = "auto") -> Timings:
    """``phoneme start end`` per line (seconds).  Blank lines and lines starting with ``#`` or ``//`` that
    are not themselves three-field records are comments."""
    labels, starts, ends, poss = [], [], [], []
    for base, text in lines(doc):
        toks = list(tokens(text, base))
        if not toks:
            continue
        first = toks[0][1]
        if first.startswith(("#", "//")) and not (len(toks) == 3 and is_num(toks[1][1]) and is_num(toks[2][1])):
            continue
        if len(toks) < 3:
            raise ParseError(f"expected 'phoneme start end', found {len(toks)} field(s)", doc,
                             toks[-1][0] + len(toks[-1][1]), source)
        if len(toks) > 3:
            raise ParseError(f"unexpected 4th field {toks[3][1]!r}; expected 'phoneme start end'", doc,
                             toks[3][0], source)
        s = number(toks[1][1], doc, toks[1][0], source, "start time")
        e = number(toks[2][1], doc, toks[2][0], source, "end time")
        labels.append(first)
        starts.append(s)
        ends.append(e)
        poss.append(toks[0][0])
    return finish(labels, starts, ends, poss, doc, source, alphabet)



def format_plain(t: Timings) -> str:
    """The plain format (round-trips through :func:`parse_plain`; times written with repr precision)."""
    return "".join(f"{lab} {float(s)!r} {float(e)!r}\n" for lab, s, e in zip(t.labels, t.start, t.end))



def _sniff(head: str, ext: str) -> int:
    return 0 if is_json(head, ext) else 1          # the fallback of every text that no other format claims


FORMAT = TimingFormat("plain", "'phoneme start end' per line, seconds; # and // comments", "auto",
                      lambda doc, source: parse_plain(doc, source), _sniff, write=format_plain)
