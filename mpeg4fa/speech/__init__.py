"""Speech-driven face animation: phoneme inventory, timing readers, rule-based coarticulation, espeak-ng.

::

    >>> from mpeg4fa.speech import parse_timings, lipsync
    >>> t = parse_timings("p 0 0.1\\na: 0.1 0.3\\n", "x.txt")
    >>> s = lipsync(t, fps=25)           # FapStream: low-level FAPs 3..60, one frame per 1/25 s

- :func:`load_phoneme_set` (``facedefs/phonemes*.toml``): mappings espeak-ng / IPA / ARPAbet / SAMPA ->
  phoneme -> MPEG-4 viseme, articulatory targets and rules;
- :func:`read_timings` / :func:`parse_timings`: plain, MBROLA .pho, TextGrid, espeak events, Polly, Azure;
- :func:`lipsync` -> :class:`~mpeg4fa.fap.stream.FapStream`; :func:`curves` continuous curves;
- :func:`say` (needs libespeak-ng): text (with emoticons) -> audio + stream, in any espeak-ng language
  (phonemes derived from IPA, :mod:`mpeg4fa.speech.ipa`; :func:`resolve_language`);
- :func:`read_audio` / :func:`audio_timings`: speech audio -> phoneme timings (forced alignment,
  recognition, acoustic fallback).
"""

from __future__ import annotations

from .audio import Audio, read_audio
from .coarticulation import Coarticulator, Segments, mouth_opening, prepare, resolve
from .languages import resolve_language
from .lipsync import EMOTICONS, curves, lipsync
from .phonemes import Phoneme, PhonemeSet, language_files, load_phoneme_set
from .recognize import AudioTimings, audio_timings
from .timings import (FORMATS, Bookmark, Timings, format_pho, format_plain, format_textgrid, parse_azure,
                      parse_espeak_events, parse_pho, parse_plain, parse_polly, parse_textgrid, parse_timings,
                      read_timings)


# The submodule is loaded here, before `say` is bound to its function: a later `import mpeg4fa.speech.say`
# finds the module in sys.modules and leaves the package's `say` the function (loading it later would rebind the
# package attribute to the module).  It is light: the espeak-ng library itself is loaded on first use.
from .say import say  # noqa: E402


__all__ = [
    "load_phoneme_set", "language_files", "Phoneme", "PhonemeSet", "Timings", "Bookmark", "FORMATS",
    "read_timings", "parse_timings", "parse_plain", "parse_pho", "parse_textgrid", "parse_espeak_events",
    "parse_polly", "parse_azure", "format_plain", "format_pho", "format_textgrid", "lipsync", "curves", "say",
    "prepare", "resolve", "Segments", "Coarticulator", "mouth_opening", "EMOTICONS",
    "resolve_language", "Audio", "read_audio", "AudioTimings", "audio_timings",
]
