"""Azure viseme events ``[{"VisemeId": n, "AudioOffset": ticks}]``: ids read as representative IPA phonemes."""

from __future__ import annotations

import re

from ...errors import ParseError
from .core import Timings, TimingFormat, is_json
from ._events import events_to_timings, field, json_items

#: Azure viseme id 0..21 -> representative IPA phoneme (Azure's viseme-to-IPA table)
AZURE_VISEMES = ("_", "ʌ", "ɑ", "ɔ", "ɛ", "ɚ", "i", "u", "o", "aʊ", "ɔɪ", "aɪ", "h", "ɹ", "l", "s", "ʃ",
                 "ð", "f", "t", "k", "p")


def parse_azure(doc: str, source: str = "<azure>") -> Timings:
    """Azure viseme events: a JSON array (or ``{"visemes": [...]}``, or JSON lines) of objects with
    ``VisemeId``/``viseme_id`` (0..21) and ``AudioOffset``/``audio_offset`` in 100-ns ticks (or
    ``offset_ms``).  Ids become representative phonemes (:data:`AZURE_VISEMES`)."""
    items = json_items(doc, source)
    if len(items) == 1 and isinstance(items[0][0], dict) and "visemes" in items[0][0]:
        inner = items[0][0]["visemes"]
        if not isinstance(inner, list):
            raise ParseError("'visemes' must be an array", doc, items[0][1], source)
        items = [(o, items[0][1]) for o in inner]
    ev = []
    for obj, pos in items:
        vid = field(obj, ("VisemeId", "viseme_id", "visemeId"), doc, pos, source, "viseme id", float)
        if vid != int(vid) or not 0 <= vid < len(AZURE_VISEMES):
            raise ParseError(f"viseme id {vid:g} is outside 0..{len(AZURE_VISEMES) - 1}", doc, pos, source)
        if isinstance(obj, dict) and "offset_ms" in obj:
            t = field(obj, ("offset_ms",), doc, pos, source, "offset", float) / 1000.0
        else:
            t = field(obj, ("AudioOffset", "audio_offset", "audioOffset"), doc, pos, source,
                      "audio offset in ticks", float) * 1e-7
        if t < 0:
            raise ParseError(f"audio offset {t:g} s is negative", doc, pos, source)
        ev.append((AZURE_VISEMES[int(vid)], t, pos))
    return events_to_timings(ev, doc, source, "ipa", None)



_KEYS = re.compile(r'"(VisemeId|viseme_id|visemeId|visemes)"')


def _sniff(head: str, ext: str) -> int:
    return 3 if is_json(head, ext) and _KEYS.search(head) else 0


FORMAT = TimingFormat("azure", 'Azure viseme events [{"VisemeId": n, "AudioOffset": ticks}]', "ipa",
                      lambda doc, source: parse_azure(doc, source), _sniff)
