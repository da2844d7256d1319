"""Languages and voices: which codes ``--lang`` accepts, and the espeak-ng voice each one speaks with.

A language code is accepted when a hand-written phoneme set exists (``facedefs/phonemes_<lang>.toml``) or
when espeak-ng has a voice for it: its voice list (``espeak_ListVoices`` through ctypes) or, without the
library, the list recorded in ``facedefs/languages.toml``.  An unknown code raises
:class:`~mpeg4fa.errors.UnsupportedError` naming the close matches (difflib).
"""

from __future__ import annotations

import ctypes
import difflib
import functools
import re
import tomllib
from dataclasses import dataclass

from ..errors import MissingDependencyError, UnsupportedError, ValidationError


class UnknownLanguageError(ValidationError, UnsupportedError):
    """A ``--lang`` that names neither a phoneme set nor an espeak-ng voice (the message lists the close
    matches)."""


@dataclass(frozen=True)
class Language:
    """A resolved ``--lang``: ``code`` (the phoneme-set language), ``voice`` (the espeak-ng voice name
    given to ``espeak_SetVoiceByName``), ``name`` (espeak-ng's voice name, e.g. "French")."""

    code: str
    voice: str
    name: str = ""


class _Voice(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("languages", ctypes.c_void_p), ("identifier", ctypes.c_char_p),
                ("gender", ctypes.c_ubyte), ("age", ctypes.c_ubyte), ("variant", ctypes.c_ubyte),
                ("xx1", ctypes.c_ubyte), ("score", ctypes.c_int), ("spare", ctypes.c_void_p)]


def _languages_field(ptr: int | None) -> list[str]:
    """espeak_VOICE.languages: (priority byte, NUL-terminated language) pairs, ended by a 0 byte."""
    out: list[str] = []
    if not ptr:
        return out
    pos = ptr
    for _ in range(16):
        prio = ctypes.c_ubyte.from_address(pos).value
        if prio == 0:
            break
        s = ctypes.string_at(pos + 1)
        out.append(s.decode("ascii", "replace"))
        pos += 2 + len(s)
    return out


@functools.lru_cache(maxsize=1)
def espeak_voices() -> tuple[tuple[str, str, tuple[str, ...]], ...]:
    """(voice name, identifier, languages) of every espeak-ng voice (``espeak_ListVoices``); empty
    without libespeak-ng."""
    from .espeak import _LOCK, AUDIO_OUTPUT_SYNCHRONOUS, INIT_DONT_EXIT, load_library

    try:
        lib = load_library()
    except MissingDependencyError:
        return ()
    lib.espeak_ListVoices.argtypes = [ctypes.c_void_p]
    lib.espeak_ListVoices.restype = ctypes.POINTER(ctypes.POINTER(_Voice))
    with _LOCK:
        if lib.espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 500, None, INIT_DONT_EXIT) <= 0:
            return ()
        arr = lib.espeak_ListVoices(None)
        out = []
        i = 0
        while arr and arr[i]:
            v = arr[i].contents
            out.append(((v.name or b"").decode("utf-8", "replace"), (v.identifier or b"").decode("utf-8", "replace"),
                        tuple(_languages_field(v.languages))))
            i += 1
    return tuple(out)


def language_files() -> list[str]:
    """Language codes with a hand-written phoneme set (``en`` plus every ``facedefs/phonemes_<lang>.toml``)."""
    from .._data import data_dir

    langs = ["en"]
    try:
        for res in data_dir("facedefs").iterdir():
            m = re.fullmatch(r"phonemes_([A-Za-z-]+)\.toml", res.name)
            if m:
                langs.append(m.group(1))
    except OSError:  # pragma: no cover
        pass
    return sorted(set(langs))


@functools.lru_cache(maxsize=1)
def _recorded() -> dict:
    from .._data import data_dir

    return tomllib.loads((data_dir("facedefs") / "languages.toml").read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=1)
def known_languages() -> dict[str, Language]:
    """Every accepted code -> :class:`Language`: espeak-ng's language codes and voice file names (from the
    library, else ``facedefs/languages.toml``), the phoneme-set files' languages, and the voice overrides
    of ``languages.toml`` (``[voice]``: code -> espeak-ng voice)."""
    rec = _recorded()
    table: dict[str, Language] = {}
    voices = espeak_voices()
    if voices:
        for pass_ in (0, 1):       # voice file names first ("fr" is the voice fr, not fr-BE's language)
            for name, ident, langs in voices:
                base = ident.rsplit("/", 1)[-1]
                for code in ((base, base.lower()) if pass_ == 0 else langs):
                    if code and code not in table:
                        table[code] = Language(code, base, name)
    else:
        for code, voice in rec.get("espeak", {}).items():
            table[code] = Language(code, str(voice))
    for code, voice in rec.get("voice", {}).items():
        table[code] = Language(code, str(voice), table[code].name if code in table else "")
    for code in language_files():
        if code not in table:
            table[code] = Language(code, code)
    return table


def resolve_language(lang: str) -> Language:
    """The :class:`Language` of code or voice name ``lang`` (case-insensitive); UnsupportedError
    listing the close matches (:class:`UnknownLanguageError`) when espeak-ng has no such voice."""
    table = known_languages()
    if lang in table:
        return table[lang]
    low = {k.lower(): v for k, v in table.items()}
    if lang.lower() in low:
        return low[lang.lower()]
    close = difflib.get_close_matches(lang.lower(), sorted(low), n=6, cutoff=0.5)
    hint = f"close matches: {', '.join(close)}" if close else "list them with: espeak-ng --voices"
    raise UnknownLanguageError(f"unknown language {lang!r}: espeak-ng has no voice {lang!r} ({hint}; phoneme "
                               f"sets available: {', '.join(language_files())}, or any espeak-ng language)")
