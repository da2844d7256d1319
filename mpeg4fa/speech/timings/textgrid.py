"""Praat TextGrid (long or short text form, UTF-8/UTF-16) with a phone tier (Montreal Forced Aligner's
``phones``); a ``words`` tier gives the word starts."""

from __future__ import annotations

import re

from ...errors import ParseError
from .core import MAX_SEGMENTS, TIME_TOLERANCE, Timings, TimingFormat, finish, is_json, is_num, number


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
        elif is_num(tok) or was_value:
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
        return pos, number(tok, doc, pos, source, what)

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
    return finish(labels, starts, ends, poss, doc, source, alphabet, words=words, duration=gx1)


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



def _sniff(head: str, ext: str) -> int:
    return 2 if not is_json(head, ext) and (head.startswith("File type") or '"ooTextFile"' in head[:200]) else 0


FORMAT = TimingFormat("textgrid", "Praat TextGrid (long or short text form), a phone tier", "auto",
                      lambda doc, source, tier=None: parse_textgrid(doc, source, tier=tier), _sniff,
                      suffixes=(".textgrid",), options=("tier",), write=format_textgrid)
