"""Amazon Polly speech marks (JSON lines or an array): visemes read as representative IPA phonemes."""

from __future__ import annotations

from ...errors import ParseError
from .core import Bookmark, Timings, TimingFormat, is_json
from ._events import events_to_timings, field, json_items

#: Amazon Polly viseme -> representative IPA phoneme
POLLY_VISEMES = {"p": "p", "t": "t", "S": "ʃ", "T": "θ", "f": "f", "k": "k", "i": "i", "r": "ɹ", "s": "s",
                 "u": "u", "@": "ə", "a": "ɑ", "e": "ɛ", "E": "ɚ", "o": "oʊ", "O": "ɔ", "sil": "_"}


def parse_polly(doc: str, source: str = "<polly>") -> Timings:
    """Amazon Polly speech marks (``{"time": ms, "type": "viseme", "value": "p"}``, JSON lines or an array).
    Visemes become representative phonemes (:data:`POLLY_VISEMES`), ``ssml`` marks bookmarks."""
    ev, marks, words = [], [], []
    for obj, pos in json_items(doc, source):
        typ = field(obj, ("type",), doc, pos, source, "mark type", str)
        t = field(obj, ("time",), doc, pos, source, "time in ms", float) / 1000.0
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
    return events_to_timings(ev, doc, source, "ipa", None, bookmarks=marks, words=words)



def _sniff(head: str, ext: str) -> int:
    return 2 if is_json(head, ext) and '"time"' in head else 0


FORMAT = TimingFormat("polly", "Amazon Polly speech marks (JSON lines or array; visemes)", "ipa",
                      lambda doc, source: parse_polly(doc, source), _sniff, suffixes=(".marks", ".jsonl"))
