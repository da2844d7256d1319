"""Prosodic events from phonemes and text: stress (espeak-ng's stress marks, ARPAbet digits, or vowel length),
phrase boundaries (punctuation, pauses) and question ends.

- :func:`from_phones`: the common core (phones with stress, punctuation marks) -> :class:`Prosody`;
- :func:`from_timings`: any phoneme timings (``mpeg4fa lipsync`` input); stress from ARPAbet digits when the
  labels carry them, else from vowel length (stressed vowels are the longer ones);
- :func:`from_speech`: an espeak-ng synthesis (``mpeg4fa say``): stress from ``espeak_TextToPhonemes``
  (the ``'`` and ``,`` marks of ``espeak-ng -x``) aligned to the phoneme events, punctuation from the text at
  each word event's text position.
"""

from __future__ import annotations

import ctypes
import difflib
import html
import re

import numpy as np

from .events import Event, Prosody

#: a silence at least this long (s) is a pause event
MIN_PAUSE_S = 0.15
_PUNCT = {",": "comma", ";": "clause", ":": "clause", ".": "sentence", "!": "sentence", "?": "question"}
_ARPA_DIGIT = re.compile(r"^[A-Za-z]+([0-2])$")


def _merge_pauses(phones: list[tuple[str, float, float, int]], duration: float) -> list[tuple[float, float]]:
    """(start, end) of silences: pause phones (merged) and gaps between phones, leading and trailing too."""
    out: list[tuple[float, float]] = []
    cur = 0.0
    for lab, s, e, _ in phones:
        if s > cur + 1e-6:
            out.append((cur, s))
        if not lab or lab.startswith("_"):
            out.append((s, e))
        cur = max(cur, e)
    if duration > cur + 1e-6:
        out.append((cur, duration))
    merged: list[tuple[float, float]] = []
    for s, e in out:
        if merged and s <= merged[-1][1] + 1e-6:
            merged[-1] = (merged[-1][0], max(merged[-1][1], e))
        else:
            merged.append((s, e))
    return merged


def from_phones(phones: list[tuple[str, float, float, int]], vowel: list[bool], words: list[float] | None = None,
                punctuation: list[tuple[float, str]] | None = None, duration: float = 0.0,
                source: str = "<prosody>", secondary: float = 0.0) -> Prosody:
    """Events from phones (label, start s, end s, stress 0/1/2) and ``vowel`` flags (one per phone).

    Accents: vowels with primary stress (strength 1), secondary ones too when ``secondary`` > 0 (at that
    strength).  Pauses: silences ≥ :data:`MIN_PAUSE_S`.  ``punctuation``: (time of the word's end, kind)
    with kind comma / clause / sentence / question; without it every pause is a clause boundary and the end
    a sentence boundary.  A question gives a boundary (sentence) and a ``question_end`` from its last
    accent (or last vowel) to its end."""
    duration = max([duration] + [p[2] for p in phones])
    ev: list[Event] = []
    for i, (lab, s, e, st) in enumerate(phones):
        if vowel[i] and st == 1:
            ev.append(Event("accent", s, e, 1.0, phone=i))
        elif vowel[i] and st == 2 and secondary > 0:
            ev.append(Event("accent", s, e, float(secondary), phone=i))
    speech_end = max([p[2] for p in phones if p[0] and not p[0].startswith("_")] or [0.0])
    for s, e in _merge_pauses(phones, duration):
        if e - s >= MIN_PAUSE_S - 1e-9 and s < speech_end:   # trailing silence: no pause to come back from
            ev.append(Event("pause", s, e))
    if punctuation is None:
        punctuation = [(e.time, "clause") for e in ev if e.type == "pause" and e.time > 0]
        punctuation.append((speech_end, "sentence"))
    accents = [e for e in ev if e.type == "accent"]
    prev_end = 0.0
    for t, kind in sorted(punctuation):
        ev.append(Event("boundary", t, t, kind="sentence" if kind == "question" else kind))
        if kind == "question":
            inside = [a for a in accents if prev_end <= a.time < t]
            if inside:
                start = inside[-1].time
            else:
                vs = [p[1] for i, p in enumerate(phones) if vowel[i] and prev_end <= p[1] < t]
                start = vs[-1] if vs else max(prev_end, t - 0.2)
            ev.append(Event("question_end", start, t))
        if kind in ("sentence", "question"):
            prev_end = t
    return Prosody(ev, list(phones), sorted(words or []), duration, source)


def from_timings(timings, lang="en", source: str | None = None) -> Prosody:
    """Events from phoneme :class:`~mpeg4fa.speech.timings.Timings` (no text): ARPAbet stress digits when
    present; otherwise the vowels at least 1.2 × the median vowel length that are the longest of their
    neighbourhood (±2 vowels), at most one per 0.3 s, get primary stress."""
    from ..speech.coarticulation import resolve
    from ..speech.phonemes import PhonemeSet, load_phoneme_set

    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    timings.check()
    phs = resolve(timings, pset)
    labels = list(timings.labels)
    stress = [0] * len(labels)
    vowel = [p.is_vowel for p in phs]
    pause = [p.is_pause for p in phs]
    digits = [_ARPA_DIGIT.match(x) for x in labels]
    if any(digits):
        stress = [int(m.group(1)) if m and vowel[i] else 0 for i, m in enumerate(digits)]
    else:
        vi = [i for i in range(len(labels)) if vowel[i]]
        d = np.array([timings.end[i] - timings.start[i] for i in vi])
        if d.size:
            med = float(np.median(d))
            last = -1e9
            for k, i in enumerate(vi):
                lo, hi = max(0, k - 2), min(len(vi), k + 3)
                if d[k] >= 1.2 * med and d[k] >= d[lo:hi].max() - 1e-9 and timings.start[i] - last >= 0.3:
                    stress[i] = 1
                    last = float(timings.start[i])
    phones = [("_" if pause[i] else labels[i], float(timings.start[i]), float(timings.end[i]), stress[i])
              for i in range(len(labels))]
    words = [float(w[0]) for w in timings.words] if timings.words else []
    if not words:   # a word start after each silence
        words = [p[1] for i, p in enumerate(phones) if not pause[i] and (i == 0 or pause[i - 1])]
    return from_phones(phones, vowel, words, None, float(timings.duration), source or timings.source)


# ---------------------------------------------------------------- espeak-ng
_STRESS_CHARS = "'" + ",%="


def espeak_stress_tokens(text: str, voice: str = "en-us") -> list[tuple[str, int]]:
    """(espeak mnemonic, stress 0/1/2) of the phonemes espeak-ng reads for ``text`` (plain text), from
    ``espeak_TextToPhonemes`` with a ``|`` separator (the ``'`` / ``,`` marks of ``espeak-ng -x``); pauses
    left out.  Needs libespeak-ng (MissingDependencyError otherwise)."""
    from ..errors import MissingDependencyError, UnsupportedError
    from ..speech import espeak as E

    lib = E.load_library()
    fn = lib.espeak_TextToPhonemes
    fn.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_int, ctypes.c_int]
    fn.restype = ctypes.c_char_p
    out: list[tuple[str, int]] = []
    with E._LOCK:
        if lib.espeak_Initialize(E.AUDIO_OUTPUT_SYNCHRONOUS, 500, None, E.INIT_PHONEME_EVENTS | E.INIT_DONT_EXIT) <= 0:
            raise MissingDependencyError("espeak_Initialize failed: is espeak-ng-data installed?")
        if lib.espeak_SetVoiceByName(voice.encode("utf-8")) != 0:
            raise UnsupportedError(f"espeak-ng has no voice {voice!r}")
        buf = ctypes.create_string_buffer(text.encode("utf-8"))
        ptr = ctypes.c_void_p(ctypes.addressof(buf))
        for _ in range(100_000):
            if not ptr.value:
                break
            r = fn(ctypes.byref(ptr), E.CHARS_UTF8, ord("|") << 8)
            for tok in re.split(r"[ |]+", (r or b"").decode("utf-8", "replace")):
                st = 1 if "'" in tok else 2 if "," in tok else 0
                name = tok.translate({ord(c): None for c in _STRESS_CHARS})
                if name and not name.startswith("_") and name != ";":
                    out.append((name, st))
    return out


def _punct_after(ssml: str, pos: int) -> str | None:
    """The punctuation right after character ``pos`` of ``ssml`` (tags and spaces skipped)."""
    i, n = pos, len(ssml)
    while i < n:
        c = ssml[i]
        if c == "<":
            j = ssml.find(">", i)
            i = n if j < 0 else j + 1
        elif c.isspace():
            i += 1
        elif c in _PUNCT:
            if c == "." and ssml[i:i + 3] == "...":
                return "sentence"
            return _PUNCT[c]
        else:
            return None
    return None


def from_speech(speech, ssml: str, voice: str = "en-us", lang="en", source: str = "<say>") -> Prosody:
    """Events of an espeak-ng synthesis (:class:`~mpeg4fa.speech.espeak.Speech` of ``ssml``): phones from its
    phoneme events, stress from :func:`espeak_stress_tokens` of the same text aligned by phoneme name,
    boundaries and question ends from the punctuation after each word."""
    from ..speech.coarticulation import resolve
    from ..speech.phonemes import PhonemeSet, load_phoneme_set

    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    t = speech.timings
    keep = [i for i in range(len(t)) if t.labels[i] != ";"]
    labels = [t.labels[i] for i in keep]
    start = [float(t.start[i]) for i in keep]
    end = [float(t.end[i]) for i in keep]
    for k in range(len(keep) - 1):          # a dropped modifier event extends the phone before it
        end[k] = max(end[k], start[k + 1])
    from ..speech.timings import Timings
    phs = resolve(Timings(labels, np.asarray(start), np.asarray(end), "espeak"), pset, "espeak")
    pause = [p.is_pause for p in phs]
    vowel = [p.is_vowel for p in phs]
    plain = html.unescape(re.sub(r"<[^>]*>", "", ssml))
    tokens = espeak_stress_tokens(plain, voice)
    speech_idx = [i for i in range(len(labels)) if not pause[i]]
    a = [labels[i] for i in speech_idx]
    b = [x[0] for x in tokens]
    stress = [0] * len(labels)
    sm = difflib.SequenceMatcher(None, a, b, autojunk=False)
    for blk in sm.get_matching_blocks():
        for k in range(blk.size):
            stress[speech_idx[blk.a + k]] = tokens[blk.b + k][1]
    phones = [("_" if pause[i] else labels[i], start[i], end[i], stress[i] if vowel[i] else 0)
              for i in range(len(labels))]
    words: list[float] = []
    punct: list[tuple[float, str]] = []
    wev = [e for e in speech.events if e["type"] == "word" and e["length"] > 0]
    for k, e in enumerate(wev):
        ts = e["audio_position_ms"] / 1000.0
        words.append(ts)
        kind = _punct_after(ssml, e["text_position"] - 1 + e["length"])
        if kind is None:
            continue
        nxt = wev[k + 1]["audio_position_ms"] / 1000.0 if k + 1 < len(wev) else speech.duration
        ends = [p[2] for i, p in enumerate(phones) if not pause[i] and ts - 1e-6 <= p[1] < nxt - 1e-6]
        punct.append((max(ends) if ends else nxt, kind))
    if not any(k in ("sentence", "question") for _, k in punct):
        last = max([p[2] for i, p in enumerate(phones) if not pause[i]] or [0.0])
        punct.append((last, "sentence"))
    return from_phones(phones, vowel, words, punct, speech.duration, source)


def utterance_prosody(utterance, voice: str = "en") -> Prosody:
    """Events of a :func:`mpeg4fa.speech.say` :class:`~mpeg4fa.speech.say.Utterance` (``voice`` as given to
    ``say``)."""
    from ..speech.say import voice_and_language

    return from_speech(utterance.speech, utterance.ssml, voice=voice_and_language(voice)[0],
                       lang=utterance.phoneme_set)
