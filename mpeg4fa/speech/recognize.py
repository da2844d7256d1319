"""Phoneme timings from speech audio: forced alignment with a transcript, phoneme recognition without,
and the language-independent fallback (:mod:`mpeg4fa.speech.acoustic`).

Methods (:func:`audio_timings`, ``method=``):

- ``pocketsphinx`` — English forced alignment with pocketsphinx's bundled US English acoustic model and
  CMU dictionary (``pocketsphinx/model/en-us``, shipped in its wheel; nothing is downloaded): word-level
  alignment of the transcript, then a second pass for phone boundaries (ARPAbet labels).
- ``espeak`` — forced alignment for any espeak-ng language: espeak-ng speaks the transcript (rate matched
  to the audio's length) and DTW maps its phoneme events onto the audio (:func:`acoustic.dtw_align`).
- ``recognise`` — without a transcript, English: pocketsphinx's phoneme-loop decoder (``allphone`` with the
  bundled phone language model ``en-us-phone.lm.bin``), with the fallback's closures laid over it (a short
  silence or a nasal murmur closes the lips where the recogniser put no bilabial).
- ``fallback`` — no recogniser: loudness and spectral shape give pseudo-phonemes
  (:func:`acoustic.fallback_timings`).
- ``auto`` — a transcript: ``pocketsphinx`` for English when every word is in its dictionary (``espeak``
  when not, or when its alignment finds no path), ``espeak`` for other languages; no transcript:
  ``recognise`` for English, ``fallback`` otherwise.

Confidence (with a transcript, :func:`acoustic.dtw_align`): 1 − DTW cost between the audio and espeak-ng's
rendering of the transcript / the cost against that rendering played backwards, in [0, 1]: measured
0.25–0.85 for matching espeak-ng speech (0.25–0.30 from a female variant against the default male voice,
≈ 0.8 from the same voice), 0.02–0.15 for a transcript of other words; below ``min_confidence`` (0.2) is an
error ("the transcript does not match the audio").
"""

from __future__ import annotations

import functools
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import Diagnostic, ValidationError
from . import acoustic
from .audio import Audio, read_audio
from .phonemes import PhonemeSet, load_phoneme_set
from .timings import Timings

METHODS = ("auto", "pocketsphinx", "espeak", "recognise", "fallback")
MIN_CONFIDENCE = 0.2
_WORD = re.compile(r"[a-z]+(?:'[a-z]+)*")


@dataclass
class AudioTimings:
    """What :func:`audio_timings` found: the ``timings``, the ``method`` used, the phoneme set
    (``pset``), the alignment ``confidence`` (None without a transcript), warnings, and the seconds
    the analysis took (``seconds``; real-time factor = seconds / audio duration)."""

    timings: Timings
    method: str
    pset: PhonemeSet
    confidence: float | None = None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    seconds: float = 0.0
    audio_duration: float = 0.0


def _model_dir() -> str:
    import pocketsphinx

    return os.path.join(pocketsphinx.get_model_path(), "en-us")


@functools.lru_cache(maxsize=1)
def _align_decoder():
    import pocketsphinx

    return pocketsphinx.Decoder(samprate=acoustic.RATE, loglevel="FATAL", bestpath=False,
                                beam=1e-200, wbeam=1e-200, pbeam=1e-200)


@functools.lru_cache(maxsize=1)
def _phone_decoder():
    import pocketsphinx

    return pocketsphinx.Decoder(samprate=acoustic.RATE, loglevel="FATAL", lm=None, bestpath=False,
                                allphone=os.path.join(_model_dir(), "en-us-phone.lm.bin"),
                                lw=2.0, beam=1e-20, pbeam=1e-20)


def transcript_words(text: str) -> list[str]:
    """Lower-case words of ``text`` (letters and inner apostrophes) for pocketsphinx's dictionary."""
    return _WORD.findall(text.lower().replace("’", "'"))


def _segments_to_timings(items: list[tuple[str, int, int]], duration: float, source: str) -> Timings:
    """(label, start frame, end frame exclusive) at 100 frames/s -> Timings (ARPAbet; noise -> SIL)."""
    labels, start, end = [], [], []
    for lab, a, b in items:
        lab = "SIL" if lab.startswith("+") or lab in ("<sil>", "<s>", "</s>") else lab
        if b <= a:
            continue
        labels.append(lab)
        start.append(a / 100.0)
        end.append(min(b / 100.0, duration))
    return Timings(labels, np.array(start), np.maximum(np.array(end), np.array(start)), alphabet="arpabet",
                   source=source, duration=duration)


def pocketsphinx_align(audio: Audio, words: list[str]) -> Timings | None:
    """Phone timings (ARPAbet) of ``words`` aligned to ``audio`` (16 kHz), or None when no alignment path
    exists (a transcript of other words, or speech the model cannot follow)."""
    d = _align_decoder()
    buf = audio.pcm16()
    try:
        d.set_align_text(" ".join(words))
    except RuntimeError:
        return None
    d.start_utt()
    d.process_raw(buf, full_utt=True)
    d.end_utt()
    if d.hyp() is None:
        return None
    try:
        d.set_alignment()
    except RuntimeError:
        return None
    d.start_utt()
    d.process_raw(buf, full_utt=True)
    d.end_utt()
    al = d.get_alignment()
    if al is None:
        return None
    items = [(p.name, int(p.start), int(p.start + p.duration)) for p in al.phones()]
    return _segments_to_timings(items, audio.duration, audio.source)


def unknown_words(words: list[str]) -> list[str]:
    """The words pocketsphinx's bundled dictionary lacks."""
    d = _align_decoder()
    return [w for w in dict.fromkeys(words) if d.lookup_word(w) is None]


def pocketsphinx_phones(audio: Audio) -> Timings:
    """Phone timings (ARPAbet) recognised by the phoneme-loop decoder."""
    d = _phone_decoder()
    d.start_utt()
    d.process_raw(audio.pcm16(), full_utt=True)
    d.end_utt()
    items = [(s.word, int(s.start_frame), int(s.end_frame) + 1) for s in d.seg()]
    return _segments_to_timings(items, audio.duration, audio.source)


def _frame_labels(t: Timings, pset: PhonemeSet, n: int) -> list[str]:
    """One IPA phoneme name per 10 ms frame (the en set's names for ARPAbet labels)."""
    out = ["_"] * n
    for lab, a, b in zip(t.labels, t.start, t.end):
        ph = pset.lookup(lab, t.alphabet)
        name = ph.name if ph is not None and not ph.is_pause else "_"
        out[int(round(a * 100)):int(round(b * 100))] = [name] * (int(round(b * 100)) - int(round(a * 100)))
    return out[:n]


def recognise_with_closures(audio: Audio, pset: PhonemeSet) -> Timings:
    """pocketsphinx phones with the fallback's closures (``p`` short silences, ``m`` murmurs) laid over
    them where the recogniser has no bilabial (IPA labels of the en set)."""
    rec = pocketsphinx_phones(audio)
    f = acoustic.features(audio.samples)
    fb = acoustic.fallback_labels(f)
    lab = _frame_labels(rec, pset, len(fb))
    lab += ["_"] * (len(fb) - len(lab))
    bil = {p.name for p in pset.phonemes.values() if p.closure == "bilabial"}
    merged = [fbl if fbl in ("p", "m") and rl not in bil else rl for rl, fbl in zip(lab, fb)]
    return acoustic.frames_to_timings(merged, source=audio.source, duration=audio.duration)


def _espeak_rendering(text: str, pset: PhonemeSet, duration: float) -> tuple[np.ndarray, Timings]:
    """espeak-ng speaking ``text`` in the set's voice, rate matched to ``duration``: (16 kHz samples, timings)."""
    from .audio import resample
    from .espeak import synthesize

    ipa = pset.events == "ipa"
    sp = synthesize(text, voice=pset.espeak_voice, rate=175, ipa=ipa)
    if duration > 0 and sp.duration > 0:
        rate = int(np.clip(175 * sp.duration / duration, 80, 450))
        if abs(rate - 175) > 10:
            sp = synthesize(text, voice=pset.espeak_voice, rate=rate, ipa=ipa)
    y = resample(sp.samples.astype(np.float32) / 32768.0, sp.sample_rate, acoustic.RATE)
    assert sp.timings is not None
    return y, sp.timings


def espeak_align(audio: Audio, text: str, pset: PhonemeSet) -> tuple[Timings, float]:
    """(timings on the audio, confidence) by DTW against espeak-ng's rendering of ``text``."""
    y, synth = _espeak_rendering(text, pset, audio.duration)
    return acoustic.dtw_align(audio.samples, y, synth, source=audio.source)


def read_transcript(transcript: str) -> str:
    """``transcript`` itself, or the text of the file it names (UTF-8)."""
    p = Path(transcript)
    try:
        if len(transcript) < 4096 and p.is_file():
            return p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValidationError(f"cannot read the transcript: {exc}", source=transcript) from None
    return transcript


def audio_timings(audio: Audio | str | os.PathLike, transcript: str | None = None, lang: str = "en",
                  method: str = "auto", min_confidence: float = MIN_CONFIDENCE) -> AudioTimings:
    """Phoneme timings of speech ``audio`` (an :class:`Audio` or a path for :func:`read_audio`); see the
    module docstring for ``method``.  ``transcript``: the words spoken (text, or a file of them)."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    t0 = time.perf_counter()
    if not isinstance(audio, Audio):
        audio = read_audio(audio, acoustic.RATE)
    diags = list(audio.diagnostics)
    pset = load_phoneme_set(lang)
    english = pset.language == "en"
    text = read_transcript(transcript) if transcript is not None else None
    if text is not None and not text.strip():
        raise ValidationError("the transcript is empty", source=str(transcript))
    conf = None
    if method == "auto":
        method = ("pocketsphinx" if english else "espeak") if text is not None else \
            ("recognise" if english else "fallback")
    if method in ("pocketsphinx", "espeak") and text is None:
        raise ValidationError(f"method {method} needs a transcript (--transcript)", source=audio.source)
    if method in ("pocketsphinx", "recognise") and not english:
        raise ValidationError(f"method {method} has an English model only; use espeak or fallback for "
                              f"{pset.language!r}", source=audio.source)
    if method == "pocketsphinx":
        words = transcript_words(text or "")
        oov = unknown_words(words)
        t = pocketsphinx_align(audio, words) if words and not oov else None
        if t is None:
            why = (f"words not in pocketsphinx's dictionary: {', '.join(oov[:8])}" if oov else
                   "pocketsphinx found no alignment path")
            diags.append(Diagnostic(f"{why}; aligned with espeak-ng instead", audio.source, code="align-espeak"))
            t, conf = espeak_align(audio, text or "", pset)
            method = "espeak"
        else:
            _, conf = espeak_align(audio, text or "", pset)
    elif method == "espeak":
        t, conf = espeak_align(audio, text or "", pset)
    elif method == "recognise":
        t = recognise_with_closures(audio, pset)
    else:
        t = acoustic.fallback_timings(audio.samples, source=audio.source)
    if conf is not None and conf < min_confidence:
        raise ValidationError(f"the transcript does not match the audio (alignment confidence {conf:.2f} < "
                              f"{min_confidence:.2f}; --min-confidence 0 to use it anyway)", source=audio.source)
    return AudioTimings(t, method, pset, conf, diags, time.perf_counter() - t0, audio.duration)
