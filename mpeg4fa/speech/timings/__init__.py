"""Phoneme timings: the :class:`Timings` container and the text formats that carry it.

One module per format (``plain``, ``pho``, ``textgrid``, ``espeak``, ``polly``, ``azure``), each exposing a
``FORMAT`` record registered in one table, :data:`FORMATS` (:mod:`.registry`): :func:`parse_timings` and
:func:`read_timings` dispatch through it and :func:`detect_format` asks each entry (suffix, then content).
Readers all return :class:`Timings`; every bad input raises :class:`~mpeg4fa.errors.ParseError` with
``file:line:col``.

========================  ===========================================================  ============
format                    layout                                                       alphabet
========================  ===========================================================  ============
``plain``                 ``phoneme start end`` per line, seconds; ``#``/``//`` comments  auto
``pho``                   MBROLA: ``phoneme duration_ms [pos% pitch_hz]...``; ``;`` comments  sampa
``textgrid``              Praat TextGrid (long or short text form, UTF-8/UTF-16), a      auto
                          phone tier (Montreal Forced Aligner's ``phones``)
``espeak``                espeak-ng event list (JSON array, ``shared/tools``' recorder)  espeak
``polly``                 Amazon Polly speech marks (JSON lines or array; visemes)      polly
``azure``                 Azure viseme events ``[{"VisemeId": n, "AudioOffset": ticks}]``  azure
========================  ===========================================================  ============

Polly and Azure carry visemes, not phonemes: each viseme is read as a representative phoneme
(:data:`POLLY_VISEMES`, :data:`AZURE_VISEMES`) and lasts until the next event; the last lasts
``LAST_EVENT_S``.
"""

from __future__ import annotations

from .azure import AZURE_VISEMES, parse_azure
from .core import (LAST_EVENT_S, MAX_BYTES, MAX_SECONDS, MAX_SEGMENTS, TIME_TOLERANCE, Bookmark, Timings,
                   TimingFormat)
from .espeak import parse_espeak_events
from .pho import format_pho, parse_pho
from .plain import format_plain, parse_plain
from .polly import POLLY_VISEMES, parse_polly
from .registry import (FORMATS, detect_format, format_timings, parse_timings, read_timings, register_timing_format,
                       timing_format)
from .textgrid import format_textgrid, parse_textgrid

__all__ = [
    "Timings", "Bookmark", "TimingFormat", "FORMATS", "register_timing_format", "timing_format", "detect_format",
    "parse_timings", "read_timings", "format_timings", "parse_plain", "format_plain", "parse_pho", "format_pho",
    "parse_textgrid", "format_textgrid", "parse_espeak_events", "parse_polly", "parse_azure", "POLLY_VISEMES",
    "AZURE_VISEMES", "MAX_BYTES", "MAX_SEGMENTS", "MAX_SECONDS", "LAST_EVENT_S", "TIME_TOLERANCE",
]
