"""espeak-ng through ctypes: audio and phoneme events from one synthesis run (no subprocess).

Needs the shared library ``libespeak-ng.so.1`` (Debian package ``espeak-ng`` / ``libespeak-ng1``); without
it :func:`synthesize` raises :class:`~mpeg4fa.errors.MissingDependencyError` naming the package.
Constants are those of ``espeak-ng/speak_lib.h``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import threading
import wave
from dataclasses import dataclass, field

import numpy as np

from .._io import atomic_path
from ..errors import MissingDependencyError, UnsupportedError
from .timings import Bookmark, Timings
from .timings.espeak import _espeak_timings

AUDIO_OUTPUT_SYNCHRONOUS = 2
INIT_PHONEME_EVENTS, INIT_PHONEME_IPA, INIT_DONT_EXIT = 0x0001, 0x0002, 0x8000
CHARS_UTF8, SSML, ENDPAUSE = 1, 0x10, 0x1000
POS_CHARACTER, PARAM_RATE = 1, 1
EV_END_LIST, EV_WORD, EV_SENTENCE, EV_MARK, EV_PHONEME, EV_SAMPLERATE = 0, 1, 2, 3, 7, 8
_LOCK = threading.Lock()  # espeak-ng keeps global state


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_void_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint), ("text_position", ctypes.c_int),
                ("length", ctypes.c_int), ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _EventId)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event))
_lib = None


def load_library():
    """The ctypes handle of libespeak-ng (cached); MissingDependencyError when absent."""
    global _lib
    if _lib is not None:
        return _lib
    names = [os.environ.get("MPEG4FA_ESPEAK_LIB"), ctypes.util.find_library("espeak-ng"), "libespeak-ng.so.1",
             "libespeak-ng.so", "libespeak-ng.dylib"]
    for n in names:
        if not n:
            continue
        try:
            lib = ctypes.CDLL(n)
            break
        except OSError:
            continue
    else:
        raise MissingDependencyError("speech synthesis needs the espeak-ng library (libespeak-ng.so.1): install "
                                     "the Debian/Ubuntu package espeak-ng (apt-get install espeak-ng)")
    lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
    lib.espeak_Initialize.restype = ctypes.c_int
    lib.espeak_SetSynthCallback.argtypes = [_CALLBACK]
    lib.espeak_SetSynthCallback.restype = None
    lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
    lib.espeak_SetVoiceByName.restype = ctypes.c_int
    lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.espeak_SetParameter.restype = ctypes.c_int
    lib.espeak_Synth.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int, ctypes.c_uint,
                                 ctypes.c_uint, ctypes.POINTER(ctypes.c_uint), ctypes.c_void_p]
    lib.espeak_Synth.restype = ctypes.c_int
    lib.espeak_Synchronize.restype = ctypes.c_int
    _lib = lib
    return lib


@dataclass
class Speech:
    """One synthesis: ``samples`` (n,) int16 mono at ``sample_rate`` Hz, the raw ``events`` (dicts in the
    ``shared/tools/espeak_phoneme_events.py`` layout) and their :class:`Timings` (espeak mnemonics)."""

    samples: np.ndarray
    sample_rate: int
    events: list[dict] = field(default_factory=list)
    timings: Timings | None = None

    @property
    def duration(self) -> float:
        return self.samples.size / float(self.sample_rate)


def synthesize(text: str, voice: str = "en-us", rate: int = 175, ssml: bool = False, ipa: bool = False) -> Speech:
    """Speak ``text`` with espeak-ng voice ``voice`` at ``rate`` words per minute.

    With ``ssml`` the text is SSML; ``<mark name="..."/>`` become bookmarks of the timings.  With ``ipa``
    the phoneme events carry IPA names (``espeakINITIALIZE_PHONEME_IPA``; pauses become ``_``) and the
    timings' alphabet is ``ipa``.
    """
    lib = load_library()
    samples: list[bytes] = []
    events: list[dict] = []

    def on_synth(wav, n, ev):
        if wav and n > 0:
            samples.append(ctypes.string_at(wav, n * 2))
        i = 0
        while ev and ev[i].type != EV_END_LIST:
            e = ev[i]
            rec = {"type_id": e.type, "audio_position_ms": e.audio_position, "text_position": e.text_position,
                   "length": e.length, "number": None, "name": None, "phoneme": None}
            if e.type == EV_PHONEME:
                rec["type"] = "phoneme"
                rec["phoneme"] = bytes(e.id.string).split(b"\0", 1)[0].decode("utf-8", "replace")
                if ipa and not rec["phoneme"]:
                    rec["phoneme"] = "_"
            elif e.type == EV_MARK:
                rec["type"] = "mark"
                rec["name"] = ctypes.string_at(e.id.name).decode("utf-8", "replace") if e.id.name else ""
            elif e.type in (EV_WORD, EV_SENTENCE, EV_SAMPLERATE):
                rec["type"] = {EV_WORD: "word", EV_SENTENCE: "sentence", EV_SAMPLERATE: "samplerate"}[e.type]
                rec["number"] = e.id.number
            else:
                rec["type"] = "other"
            events.append(rec)
            i += 1
        return 0

    cb = _CALLBACK(on_synth)
    with _LOCK:
        sr = lib.espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 500, None,
                                   INIT_PHONEME_EVENTS | INIT_DONT_EXIT | (INIT_PHONEME_IPA if ipa else 0))
        if sr <= 0:
            raise MissingDependencyError(f"espeak_Initialize failed ({sr}): is the espeak-ng-data package "
                                         "installed? (apt-get install espeak-ng)")
        lib.espeak_SetSynthCallback(cb)
        if lib.espeak_SetVoiceByName(voice.encode("utf-8")) != 0:
            raise UnsupportedError(f"espeak-ng has no voice {voice!r} (list them with: espeak-ng --voices)")
        lib.espeak_SetParameter(PARAM_RATE, int(rate), 0)
        flags = CHARS_UTF8 | ENDPAUSE | (SSML if ssml else 0)
        buf = ctypes.create_string_buffer(text.encode("utf-8"))
        uid = ctypes.c_uint(0)
        err = lib.espeak_Synth(buf, len(buf), 0, POS_CHARACTER, 0, flags, ctypes.byref(uid), None)
        if err != 0:
            raise UnsupportedError(f"espeak_Synth failed ({err})")
        lib.espeak_Synchronize()
    for e in events:
        if e["type"] == "samplerate" and e["number"]:
            sr = e["number"]
    pcm = np.frombuffer(b"".join(samples), dtype="<i2").astype(np.int16)
    timings = events_to_timings(events, pcm.size / float(sr))
    if ipa:
        timings.alphabet = "ipa"
    return Speech(pcm, int(sr), events, timings)


def events_to_timings(events: list[dict], duration: float | None = None, source: str = "<espeak>") -> Timings:
    """Timings from espeak event dicts (phonemes last until the next phoneme event)."""
    ev = [(e["phoneme"], e["audio_position_ms"] / 1000.0, 0) for e in events if e["type"] == "phoneme"]
    marks = [Bookmark(e["audio_position_ms"] / 1000.0, e["name"] or "") for e in events if e["type"] == "mark"]
    words = [(e["audio_position_ms"] / 1000.0, str(e["text_position"])) for e in events if e["type"] == "word"]
    last = max([x[1] for x in ev] + [duration or 0.0])
    t = _espeak_timings(ev, "", source, marks, words, last)
    t.positions = None
    return t


def write_wav(path: str | os.PathLike, samples: np.ndarray, sample_rate: int) -> None:
    """Mono 16-bit PCM WAV, written atomically."""
    data = np.asarray(samples, dtype="<i2").tobytes()
    with atomic_path(path) as tmp:
        with wave.open(str(tmp), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(int(sample_rate))
            w.writeframes(data)
