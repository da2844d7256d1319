"""Prosodic events from audio: pitch accents from F0 peaks and energy, pauses from energy, question ends from
a final F0 rise.  F0 and intensity come from Praat's trackers through praat-parselmouth.

Pitch accent: a local maximum (±0.1 s) of the smoothed F0 contour (semitones re 100 Hz, voiced frames only)
at least :data:`ACCENT_RISE_ST` above the local baseline (the 20th percentile of F0 within ±0.75 s, which
follows the declination), in a frame whose intensity is
within :data:`ACCENT_DB` of the utterance's loudest; accents at least :data:`MIN_ACCENT_GAP_S` apart (the
more prominent one kept).  Pause: intensity more than :data:`SILENCE_DB` below the maximum for at least
``MIN_PAUSE_S``.  Question end: F0 over the last 0.3 s of voicing before a pause (or the end) rises by at
least :data:`QUESTION_RISE_ST` (pauses of 0.25 s or more: a comma's short pause with a continuation rise is no
question).  Audio has no phones: the generator then measures nods in seconds
(personality ``phone_s``).  "Words" (blink places) are the speech onsets after silences and dips.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import MissingDependencyError, ParseError
from .events import Event, Prosody
from .extract import MIN_PAUSE_S

ACCENT_RISE_ST = 0.8
ACCENT_DB = 12.0
MIN_ACCENT_GAP_S = 0.3
SILENCE_DB = 28.0
QUESTION_RISE_ST = 2.0
TIME_STEP = 0.01
AUDIO_SUFFIXES = (".wav", ".aif", ".aiff", ".flac", ".mp3", ".ogg")


def _parselmouth():
    try:
        import parselmouth
    except ImportError as exc:  # pragma: no cover - a required dependency
        raise MissingDependencyError("prosody from audio needs praat-parselmouth (pip install "
                                     "praat-parselmouth)") from exc
    return parselmouth


def load_sound(path: str | os.PathLike):
    """A parselmouth Sound from an audio file (ParseError when it cannot be read)."""
    pm = _parselmouth()
    try:
        snd = pm.Sound(os.fspath(path))
    except Exception as exc:  # parselmouth raises PraatError (a RuntimeError) with Praat's message
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ParseError(f"cannot read audio: {msg}", source=os.fspath(path)) from None
    if snd.n_channels > 1:
        snd = snd.convert_mono()
    return snd


def from_audio(sound, sample_rate: float | None = None, source: str = "<audio>") -> Prosody:
    """Events of ``sound``: a path, a parselmouth Sound, or samples ((n,) int16 / float) with
    ``sample_rate`` Hz."""
    pm = _parselmouth()
    if isinstance(sound, (str, os.PathLike)):
        source = os.fspath(sound)
        snd = load_sound(sound)
    elif isinstance(sound, np.ndarray):
        x = sound.astype(np.float64)
        if sound.dtype == np.int16:
            x /= 32768.0
        snd = pm.Sound(x, sampling_frequency=float(sample_rate or 22050))
    else:
        snd = sound
    dur = float(snd.duration)
    if dur < 0.05:
        return Prosody([], [], [], dur, source)
    pitch = snd.to_pitch(time_step=TIME_STEP, pitch_floor=75.0, pitch_ceiling=500.0)
    f0 = np.asarray(pitch.selected_array["frequency"], float)
    tp = np.asarray(pitch.xs(), float)
    inten = snd.to_intensity(minimum_pitch=75.0, time_step=TIME_STEP)
    ti = np.asarray(inten.xs(), float)
    db = np.asarray(inten.values, float).reshape(-1)
    if db.size == 0:
        return Prosody([], [], [], dur, source)
    db_at = np.interp(tp, ti, db)
    loud = float(np.nanmax(db))

    # pauses and speech segments
    silent = np.interp(np.arange(0, dur, TIME_STEP), ti, db) < loud - SILENCE_DB
    grid = np.arange(silent.size) * TIME_STEP
    ev: list[Event] = []
    onsets: list[float] = []
    k = 0
    speech_end = float(grid[~silent][-1]) if (~silent).any() else 0.0
    while k < silent.size:
        j = k
        while j < silent.size and silent[j] == silent[k]:
            j += 1
        s, e = float(grid[k]), float(grid[j - 1] + TIME_STEP)
        if silent[k] and e - s >= MIN_PAUSE_S and s < speech_end and s > 0:
            ev.append(Event("pause", s, min(e, dur)))
            ev.append(Event("boundary", s, s, kind="clause"))
        if not silent[k]:
            onsets.append(s)
        k = j

    # smoothed F0 in semitones over voiced frames
    voiced = f0 > 0
    st = np.full(f0.shape, np.nan)
    st[voiced] = 12 * np.log2(f0[voiced] / 100.0)
    sm = st.copy()
    for i in np.flatnonzero(voiced).tolist():
        w = st[max(0, i - 2):i + 3]
        sm[i] = np.nanmean(w)
    cands = []
    half = int(0.75 / TIME_STEP)
    for i in range(1, sm.size - 1):
        if not voiced[i] or np.isnan(sm[i]):
            continue
        nb = sm[max(0, i - 10):i + 11]
        if sm[i] < np.nanmax(nb) - 1e-9:
            continue
        around = sm[max(0, i - half):i + half + 1]
        base = np.nanpercentile(around, 20)
        rise = sm[i] - base
        if rise >= ACCENT_RISE_ST and db_at[i] >= loud - ACCENT_DB:
            cands.append((float(rise), float(tp[i])))
    kept: list[tuple[float, float]] = []
    for rise, t in sorted(cands, reverse=True):
        if all(abs(t - u) >= MIN_ACCENT_GAP_S for _, u in kept):
            kept.append((rise, t))
    for rise, t in kept:
        ev.append(Event("accent", max(0.0, t - 0.05), min(dur, t + 0.05), float(min(1.0, rise / 4.0))))

    # question ends: final rise before each pause and before the end
    ends = [e.time for e in ev if e.type == "pause" and e.end - e.time >= 0.25] + [speech_end]
    for t_end in ends:
        m = voiced & (tp <= t_end) & (tp >= t_end - 0.6)
        idx = np.flatnonzero(m)
        if idx.size < 6:
            continue
        last = idx[tp[idx] >= tp[idx[-1]] - 0.3]
        if last.size >= 4 and sm[last[-1]] - np.nanmin(sm[last]) >= QUESTION_RISE_ST \
                and np.nanargmin(sm[last]) < last.size - 2:
            ev.append(Event("question_end", float(tp[last[0]]), float(tp[last[-1]])))
    ev.append(Event("boundary", speech_end, speech_end, kind="sentence"))
    return Prosody(ev, [], onsets, dur, source)
