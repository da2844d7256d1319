"""Text -> speech + FAP stream: emoticons become SSML marks (FAP 2 bookmarks at their word), espeak-ng
speaks the text, its phoneme events drive :func:`~mpeg4fa.speech.lipsync.lipsync`."""

from __future__ import annotations

import re
from dataclasses import dataclass
from xml.sax.saxutils import escape

from ..fap.stream import FapStream
from .espeak import Speech, synthesize
from .lipsync import EMOTICON_RE, lipsync
from .phonemes import PhonemeSet, language_files, load_phoneme_set


@dataclass
class Utterance:
    """What :func:`say` returns: the FAP ``stream``, the ``speech`` (audio + timings), the phoneme set,
    and the SSML text given to espeak-ng."""

    stream: FapStream
    speech: Speech
    phoneme_set: PhonemeSet
    ssml: str


def emoticons_to_ssml(text: str) -> tuple[str, list[str]]:
    """SSML for ``text`` with each emoticon removed and a ``<mark name="emo:EMOTICON"/>`` put at the start
    of the word it follows (the next word when it opens the text).  Returns (ssml, emoticons found)."""
    found: list[str] = []
    marks: list[tuple[int, str]] = []  # (position in cleaned text, emoticon)
    clean = []
    pos = 0
    for m in EMOTICON_RE.finditer(text):
        # an emoticon must stand alone (not inside a word such as "x:)y" is still accepted)
        clean.append(text[pos:m.start()])
        cleaned_so_far = "".join(clean)
        stripped = cleaned_so_far.rstrip()
        w = re.search(r"[\w'’-]+[^\w\s]*$", stripped)
        at = w.start() if w else len(cleaned_so_far)
        marks.append((at, m.group(0)))
        found.append(m.group(0))
        pos = m.end()
    clean.append(text[pos:])
    plain = "".join(clean)
    out, last = [], 0
    for at, emo in sorted(marks, key=lambda x: x[0]):
        out.append(escape(plain[last:at]))
        out.append(f'<mark name="emo:{escape(emo, {chr(34): "&quot;"})}"/>')
        last = at
    out.append(escape(plain[last:]))
    return "<speak>" + "".join(out) + "</speak>", found


def voice_and_language(voice: str) -> tuple[str, str]:
    """(espeak voice, phoneme-set language) for ``--lang``: a language code with a hand-written phoneme
    set uses that set's espeak voice (``en`` -> ``en-us``); an espeak voice whose prefix has one
    (``en-gb``, ``es-419``) uses that set; any other language espeak-ng speaks uses its voice and a set
    derived from IPA (:func:`~mpeg4fa.speech.languages.resolve_language`: an unknown name is an
    UnsupportedError with the close matches)."""
    from .languages import resolve_language

    langs = language_files()
    if voice in langs:
        return load_phoneme_set(voice).espeak_voice, voice
    info = resolve_language(voice)
    prefix = voice.split("-")[0]
    return info.voice, prefix if prefix in langs else info.code


def say(text: str, voice: str | None = None, fps: float = 25.0, rate: int = 175, expressions: bool = True,
        jaw_gain: float | None = None, press: float | None = None, calibration: dict | None = None,
        lang: str | None = None) -> Utterance:
    """Speak ``text`` and make its FAP stream (phoneme events -> coarticulation -> FAPs; emoticons ->
    FAP 2).  ``lang`` (or its older name ``voice``): a language code or espeak-ng voice (default ``en``);
    languages without a hand-written phoneme set get IPA phoneme events and targets derived from IPA.
    ``jaw_gain``/``press``/``calibration``: closure calibration (see :func:`~mpeg4fa.speech.lipsync.lipsync`).
    Raises MissingDependencyError when libespeak-ng is missing."""
    espeak_voice, code = voice_and_language(lang or voice or "en")
    pset = load_phoneme_set(code) if code in language_files() else load_phoneme_set(lang or voice or "en")
    ssml, _ = emoticons_to_ssml(text)
    speech = synthesize(ssml, voice=espeak_voice, rate=rate, ssml=True, ipa=pset.events == "ipa")
    assert speech.timings is not None
    stream = lipsync(speech.timings, fps=fps, lang=pset, expressions=expressions, name="mpeg4fa-say",
                     jaw_gain=jaw_gain, press=press, calibration=calibration)
    return Utterance(stream, speech, pset, ssml)
