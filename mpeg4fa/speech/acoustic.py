"""Language-independent analysis of speech audio: frame features, the fallback lip sync from loudness and
spectral shape, and forced alignment by dynamic time warping against espeak-ng's own rendering of the
transcript.

Frames: 25 ms Hann windows every 10 ms (100 frames/s) of 16 kHz mono audio.  Features per frame
(:func:`features`): level in dB relative to the loud speech (95th percentile), spectral centroid (Hz), the
energy shares below 400 Hz (voicing / nasal murmur) and above 3.5 kHz (frication, bursts), and 13 MFCCs
(26 mel bands, for alignment).

**Fallback** (:func:`fallback_timings`): each frame becomes one of a few IPA pseudo-phonemes whose targets
(``facedefs/ipa.toml``) give the mouth shape: silence ``_``; a closure (``p``: a short silence inside speech —
a stop's closure before its burst; ``m``: a quiet, low-frequency murmur — a nasal or voiced closure); frication
``s``; and vowels by loudness (jaw) and spectral centroid (spread vs rounded): ``a``, ``ɛ``, ``ə``, ``i``,
``o``, ``u``.  No recogniser, no language: it works on any speech.

**Alignment** (:func:`dtw_align`): the transcript is spoken by espeak-ng (the language's voice, IPA phoneme
events), both signals are turned into MFCCs (mean and variance normalised per signal), and a dynamic time
warping path (steps (1,0), (1,1), (1,2): the synthetic speech may run 0–2 × as fast as the real one) maps
each synthetic phoneme boundary onto the audio.  Confidence: its cost relative to the cost against the
synthetic speech played backwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .timings import Timings

RATE = 16000
HOP = 160
WIN = 400
NFFT = 512
#: largest DTW problem (audio frames × synthetic frames): 2 minutes against 2 minutes
MAX_DTW_CELLS = 12000 * 12000


@dataclass
class Features:
    """Per-frame features (F frames at 100 /s): ``db`` (F,) level re the 95th percentile (dB); ``centroid``
    (F,) Hz; ``low`` / ``high`` (F,) energy shares below 400 Hz / above 3.5 kHz; ``mfcc`` (F, 13)."""

    db: np.ndarray
    centroid: np.ndarray
    low: np.ndarray
    high: np.ndarray
    mfcc: np.ndarray

    @property
    def times(self) -> np.ndarray:
        """(F,) frame centre times (s)."""
        return (np.arange(self.db.size) * HOP + WIN / 2) / RATE


def _mel_filters(n_mels: int = 26) -> np.ndarray:
    """(n_mels, NFFT/2+1) triangular mel filters, 60 Hz .. 7.6 kHz."""
    def mel(f):
        return 2595.0 * np.log10(1 + f / 700.0)

    def hz(m):
        return 700.0 * (10 ** (m / 2595.0) - 1)

    edges = hz(np.linspace(mel(60.0), mel(7600.0), n_mels + 2))
    freqs = np.fft.rfftfreq(NFFT, 1 / RATE)
    fb = np.zeros((n_mels, freqs.size))
    for i in range(n_mels):
        lo, c, hi = edges[i:i + 3]
        fb[i] = np.clip(np.minimum((freqs - lo) / (c - lo), (hi - freqs) / (hi - c)), 0, None)
    return fb


_MEL = None


def features(samples: np.ndarray) -> Features:
    """:class:`Features` of (n,) float samples at 16 kHz."""
    global _MEL
    from scipy.fft import dct

    x = np.asarray(samples, np.float64)
    if x.size < WIN:
        x = np.pad(x, (0, WIN - x.size))
    n = 1 + (x.size - WIN) // HOP
    idx = np.arange(WIN)[None, :] + HOP * np.arange(n)[:, None]
    frames = x[idx] * np.hanning(WIN)[None, :]
    spec = np.abs(np.fft.rfft(frames, NFFT, axis=1)) ** 2                  # (F, 257)
    freqs = np.fft.rfftfreq(NFFT, 1 / RATE)
    total = spec[:, freqs >= 60].sum(axis=1) + 1e-12
    energy = 10 * np.log10(total)
    ref = float(np.percentile(energy, 95))
    db = energy - ref
    centroid = (spec * freqs[None, :]).sum(axis=1) / (spec.sum(axis=1) + 1e-12)
    low = spec[:, (freqs >= 60) & (freqs < 400)].sum(axis=1) / total
    high = spec[:, freqs >= 3500].sum(axis=1) / total
    if _MEL is None:
        _MEL = _mel_filters()
    logmel = np.log(spec @ _MEL.T + 1e-10)
    mfcc = dct(logmel, type=2, axis=1, norm="ortho")[:, :13]
    return Features(db, centroid, low, high, mfcc)


# -- the fallback -------------------------------------------------------------------------------------------
#: thresholds of the fallback classifier (dB re loud speech, energy shares, Hz), tuned on espeak-ng English
#: (6 sentences × 3 male voices and 2 female variants; benchmarks/speech_audio.py measures other sentences).
#: A murmur is quiet, without frication, and either low-frequency (≥ 80 % below 400 Hz: low voices) or dark
#: (centroid < 600 Hz: also high voices, whose harmonics lie above 400 Hz)
FALLBACK = {"silence_db": -38.0, "gap_max_s": 0.25, "murmur_db": -6.0, "murmur_low": 0.8,
            "murmur_high": 0.05, "murmur_centroid_hz": 600.0, "fric_high": 0.35, "loud_db": -6.0, "mid_db": -12.0,
            "front_hz": 1900.0, "back_hz": 950.0, "min_segment_s": 0.03}


def fallback_labels(f: Features, params: dict | None = None) -> list[str]:
    """One IPA label per frame (see the module docstring)."""
    p = FALLBACK | (params or {})
    lab = np.full(f.db.size, "ə", dtype=object)
    sil = f.db < p["silence_db"]
    fric = ~sil & (f.high >= p["fric_high"])
    murmur = (~sil & ~fric & (f.db < p["murmur_db"]) & (f.high < p["murmur_high"])
              & ((f.low >= p["murmur_low"]) | (f.centroid < p["murmur_centroid_hz"])))
    vowel = ~sil & ~fric & ~murmur
    lab[vowel & (f.db >= p["loud_db"])] = "a"
    lab[vowel & (f.db < p["loud_db"]) & (f.db >= p["mid_db"])] = "ɛ"
    front = vowel & (f.centroid >= p["front_hz"]) & (f.db < p["loud_db"])
    back = vowel & (f.centroid <= p["back_hz"])
    lab[front] = "i"
    lab[back & (f.db >= p["mid_db"])] = "o"
    lab[back & (f.db < p["mid_db"])] = "u"
    lab[fric] = "s"
    lab[murmur] = "m"
    # silences: short ones inside speech are closures (a stop before its burst), long ones pauses
    lab[sil] = "_"
    i = 0
    n = lab.size
    gap_max = int(round(p["gap_max_s"] * 100))
    while i < n:
        if sil[i]:
            j = i
            while j < n and sil[j]:
                j += 1
            if i > 0 and j < n and (j - i) <= gap_max:
                lab[i:j] = "p"
            i = j
        else:
            i += 1
    return list(lab)


def frames_to_timings(labels: list[str], min_frames: int = 3, keep: tuple[str, ...] = ("p", "m"),
                      source: str = "<audio>", duration: float | None = None) -> Timings:
    """Runs of equal frame labels -> Timings (alphabet ipa); runs shorter than ``min_frames`` join the
    previous run, except closures (``keep``), which are kept from 2 frames (20 ms)."""
    runs: list[list] = []
    for k, lab in enumerate(labels):
        if runs and runs[-1][0] == lab:
            runs[-1][2] = k + 1
        else:
            runs.append([lab, k, k + 1])
    merged: list[list] = []
    for r in runs:
        short = (r[2] - r[1]) < (2 if r[0] in keep else min_frames)
        if merged and short:
            merged[-1][2] = r[2]
        elif merged and merged[-1][0] == r[0]:
            merged[-1][2] = r[2]
        else:
            merged.append(r)
    start = np.array([r[1] * HOP / RATE for r in merged])
    end = np.array([r[2] * HOP / RATE for r in merged])
    if merged:
        start[0] = 0.0
        if duration is not None:
            end[-1] = max(end[-1], duration)
    return Timings([r[0] for r in merged], start, end, alphabet="ipa", source=source,
                   duration=float(end[-1]) if merged else float(duration or 0.0))


def fallback_timings(samples: np.ndarray, source: str = "<audio>", params: dict | None = None) -> Timings:
    """Timings (IPA pseudo-phonemes) from the audio alone: (n,) float samples at 16 kHz."""
    f = features(samples)
    return frames_to_timings(fallback_labels(f, params), source=source, duration=samples.size / RATE)


# -- alignment by DTW against espeak-ng ---------------------------------------------------------------------
def _normalised(m: np.ndarray) -> np.ndarray:
    return (m - m.mean(axis=0)) / (m.std(axis=0) + 1e-6)


def dtw_path(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """For (Fa, D) query ``a`` and (Fb, D) reference ``b``: (Fa,) index into b for each frame of a (a
    monotone warping path with steps of 0, 1 or 2 reference frames per query frame, from (0, 0) to the
    end of both) and the mean Euclidean cost per frame along it."""
    Fa, Fb = a.shape[0], b.shape[0]
    if Fa * Fb > MAX_DTW_CELLS:
        from ..errors import LimitError

        raise LimitError(f"alignment of {Fa / 100:.0f} s against {Fb / 100:.0f} s of speech exceeds the limit "
                         f"({MAX_DTW_CELLS:.0e} frame pairs): split the audio and transcript")
    a32, b32 = a.astype(np.float32), b.astype(np.float32)
    bb = (b32 * b32).sum(axis=1)
    cols = np.arange(Fb)
    back = np.zeros((Fa, Fb), np.int8)

    def row_cost(i: int) -> np.ndarray:
        return np.sqrt(np.maximum((a32[i] @ a32[i]) + bb - 2 * (b32 @ a32[i]), 0)).astype(np.float64)

    prev = np.full(Fb, np.inf)
    prev[0] = row_cost(0)[0]
    inf2 = np.array([np.inf, np.inf])
    for i in range(1, Fa):
        stack = np.stack([prev, np.concatenate((inf2[:1], prev[:-1])), np.concatenate((inf2, prev[:-2]))[:Fb]])
        k = np.argmin(stack, axis=0)
        prev = row_cost(i) + stack[k, cols]
        back[i] = k
    j = Fb - 1
    if not np.isfinite(prev[j]):
        j = int(np.argmin(prev))
    total = prev[j]
    path = np.zeros(Fa, np.int64)
    for i in range(Fa - 1, -1, -1):
        path[i] = j
        j = max(j - int(back[i, j]), 0)
    return path, float(total / Fa)


def dtw_align(samples: np.ndarray, synth_samples: np.ndarray, synth: Timings,
              source: str = "<audio>") -> tuple[Timings, float]:
    """Map the phoneme boundaries of ``synth`` (timings of ``synth_samples``, both 16 kHz) onto
    ``samples``: (timings on the audio, confidence).  Features: MFCC 1–12 (c0, the level, left out), mean
    and variance normalised per signal.  Confidence = 1 − cost / cost of the same alignment against the
    synthetic speech played backwards (same speaker, same sounds, wrong order), clipped to [0, 1]: the
    absolute cost depends on how alike the two voices are, the ratio on whether the words match."""
    fa, fb = features(samples), features(synth_samples)
    a, b = _normalised(fa.mfcc[:, 1:]), _normalised(fb.mfcc[:, 1:])
    path, cost = dtw_path(a, b)
    _, cost_rev = dtw_path(a, b[::-1])
    conf = float(np.clip(1.0 - cost / max(cost_rev, 1e-9), 0.0, 1.0))
    # for each synthetic frame, the first audio frame mapped to it or beyond
    synth_frame_times = fb.times
    audio_times = fa.times
    # inverse map: time in synth -> time in audio (monotone, interpolated)
    ref_t = synth_frame_times[path]
    uniq_ref, first = np.unique(ref_t, return_index=True)

    def to_audio(t: float) -> float:
        return float(np.interp(t, uniq_ref, audio_times[first]))

    dur = samples.size / RATE
    starts = np.array([0.0 if k == 0 else to_audio(float(s)) for k, s in enumerate(synth.start)])
    ends = np.append(starts[1:], dur)
    ends = np.maximum(ends, starts)
    t = Timings(list(synth.labels), starts, ends, alphabet=synth.alphabet, source=source, duration=dur)
    return t, conf
