"""espeak-ng synthesis events as JSON (``shared/tools/espeak_phoneme_events.py`` layout); espeak labels."""

from __future__ import annotations

from ...errors import ParseError
from .core import TIME_TOLERANCE, Bookmark, Timings, TimingFormat, is_json
from ._events import events_to_timings, field, json_items


def parse_espeak_events(doc: str, source: str = "<espeak>") -> Timings:
    """espeak-ng synthesis events as JSON (``shared/tools/espeak_phoneme_events.py`` layout): phoneme
    events start phonemes that last until the next phoneme event; ``mark`` events become bookmarks and
    ``word`` events words.  Zero-length pauses (the final ``_``) are dropped."""
    ev, marks, words, last = [], [], [], None
    for obj, pos in json_items(doc, source):
        etype = field(obj, ("type",), doc, pos, source, "event type", str)
        t = field(obj, ("audio_position_ms",), doc, pos, source, "audio position", float) / 1000.0
        if t < 0:
            raise ParseError(f"audio_position_ms {t * 1000:g} is negative", doc, pos, source)
        last = t if last is None else max(last, t)
        if etype == "phoneme":
            ph = field(obj, ("phoneme",), doc, pos, source, "phoneme name", str)
            ev.append((ph, t, pos))
        elif etype == "mark":
            marks.append(Bookmark(t, str(obj.get("name") or "")))
        elif etype == "word":
            words.append((t, str(obj.get("text_position"))))
    return _espeak_timings(ev, doc, source, marks, words, last)


def _espeak_timings(ev, doc, source, marks, words, last) -> Timings:
    t = events_to_timings(ev, doc, source, "espeak", last, bookmarks=marks, words=words,
                           duration=last or 0.0)
    keep = [i for i in range(len(t)) if not (t.end[i] - t.start[i] <= TIME_TOLERANCE and t.labels[i].startswith("_"))]
    if len(keep) != len(t):
        t = Timings([t.labels[i] for i in keep], t.start[keep], t.end[keep], t.alphabet, t.source,
                    [t.positions[i] for i in keep] if t.positions else None, t.bookmarks, t.words, t.duration)
    return t



def _sniff(head: str, ext: str) -> int:
    if not is_json(head, ext):
        return 0
    return 4 if '"audio_position_ms"' in head else 1    # also the fallback of JSON that no other format claims


FORMAT = TimingFormat("espeak", "espeak-ng event list (JSON array, shared/tools' recorder)", "espeak",
                      lambda doc, source: parse_espeak_events(doc, source), _sniff)
