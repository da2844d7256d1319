"""The receiver's face: a :class:`~.session.Timeline` to FAP frames.  The phonemes go through the local
coarticulation (:func:`mpeg4fa.speech.lipsync`, gaps of lost packets are pauses); the FAP events are
evaluated along their time curves (step, linear, smooth) and added to the FAPs lipsync sets (set alone
elsewhere); FAPs 69..74 become FAP 2 (the two strongest expressions, as select/intensity pairs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..fap.stream import FapStream
from . import packet as P
from .session import Timeline

#: phonemes this far (s) around a rendered span are given to the coarticulation (its context)
CONTEXT_S = 1.0


@dataclass
class FapFrame:
    """One frame: ``time`` s (media time), ``mask`` (68,) bool and ``values`` (68,) float32 as a
    :class:`~mpeg4fa.fap.stream.FapStream` row (column i = FAP i+1), ``expression`` (6,) int16 (FAP 2)."""

    time: float
    mask: np.ndarray
    values: np.ndarray
    expression: np.ndarray

    def faps(self) -> dict[int, float]:
        """{FAP number: value} of the low-level FAPs set in this frame."""
        return {int(i) + 1: float(self.values[i]) for i in np.flatnonzero(self.mask) if i >= 2}

    def to_json(self) -> dict:
        d: dict = {"t": round(self.time, 4), "faps": {str(k): round(v, 2) for k, v in self.faps().items()}}
        if self.mask[1]:
            d["expression"] = [int(x) for x in self.expression[:4]]
        return d


def _curve(u: np.ndarray, curve: int) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    if curve == P.CURVE_STEP:
        return np.ones_like(u)
    if curve == P.CURVE_LINEAR:
        return u
    return u * u * (3 - 2 * u)


def fap_values(tl: Timeline, fap: int, t_ms: np.ndarray) -> np.ndarray:
    """(T,) float64 value of ``fap`` at times ``t_ms`` (sorted) from its events and recovery corrections."""
    out = np.zeros(t_ms.size)
    segs = tl.segments(fap)
    v_prev_fn = (0.0, 0.0, 0.0, 0, P.CURVE_STEP)    # (start, from, to, transition, curve) of the running motion

    def value_at(seg, t: float) -> float:
        s, a, b, d, c = seg
        u = np.array([(t - s) / d if d > 0 else 1.0])
        return float(a + (b - a) * _curve(u, c)[0])

    cur = v_prev_fn
    for k, (s, target, d, c) in enumerate(segs):
        start_val = value_at(cur, s) if s >= cur[0] else cur[1]
        cur = (float(s), start_val, float(target), d, c)
        end = segs[k + 1][0] if k + 1 < len(segs) else math.inf
        i0, i1 = np.searchsorted(t_ms, [s, end])
        if i1 > i0:
            tt = t_ms[i0:i1]
            u = (tt - s) / d if d > 0 else np.ones(tt.size)
            out[i0:i1] = start_val + (target - start_val) * _curve(u, c)
    return out


def render(tl: Timeline, fps: float, first: int, count: int, lang="en") -> FapStream:
    """Frames ``first`` .. ``first+count-1`` (frame n at media time n/fps) as a FapStream."""
    from ..speech.lipsync import lipsync
    from ..speech.phonemes import PhonemeSet, load_phoneme_set
    from ..speech.timings import Timings

    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    st = FapStream.empty(count, fps, name="mpeg4fa-pfap")
    st.frame_numbers = np.arange(first, first + count, dtype=np.int64)
    t = st.times
    lo, hi = first / fps - CONTEXT_S, (first + count) / fps + CONTEXT_S
    phs = [p for p in tl.phonemes() if p.end_ms / 1000 > lo and p.start_ms / 1000 < hi]
    if phs:
        pad = int(math.ceil(CONTEXT_S * fps))
        shift = (first - pad) / fps            # lipsync frames from 0: frame j is our frame first - pad + j
        labels, starts, ends = [], [], []
        cursor = 0.0
        for p in phs:
            a, b = max(p.start_ms / 1000 - shift, 0.0), p.end_ms / 1000 - shift
            if b <= cursor + 1e-9:
                continue
            a = max(a, cursor)
            if a > cursor + 1e-6:
                labels.append("_")
                starts.append(cursor)
                ends.append(a)
            labels.append(p.phoneme)
            starts.append(a)
            ends.append(b)
            cursor = b
        n_total = pad + count
        tim = Timings(labels, np.asarray(starts), np.asarray(ends), "ipa", source=tl.source, duration=max(cursor, n_total / fps))
        ls = lipsync(tim, fps=fps, lang=pset, expressions=False)
        rows = slice(pad, pad + count)
        got = ls.values[rows]
        st.mask[:got.shape[0]] = ls.mask[rows]
        st.values[:got.shape[0]] = got
    t_ms = t * 1000.0
    inten = np.zeros((7, count))
    for f in tl.faps():
        v = fap_values(tl, f, t_ms)
        if f in P.EXPRESSION_FAPS:
            inten[f - 68] = np.clip(v, 0, 63)
            continue
        c = f - 1
        base = np.where(st.mask[:, c], st.values[:, c], 0.0)
        st.values[:, c] = (base + v).astype(np.float32)
        st.mask[:, c] = True
    if inten.any():
        order = np.argsort(-inten, axis=0, kind="stable")
        cols = np.arange(count)
        i1 = np.rint(inten[order[0], cols]).astype(np.int16)
        i2 = np.rint(inten[order[1], cols]).astype(np.int16)
        st.expression[:, 0] = np.where(i1 > 0, order[0], 0)
        st.expression[:, 1] = i1
        st.expression[:, 2] = np.where(i2 > 0, order[1], 0)
        st.expression[:, 3] = i2
        st.mask[:, 1] = True
    return st


def to_stream(tl: Timeline, fps: float = 25.0, lang="en") -> FapStream:
    """The whole received content as one stream, frames 0 .. end (media time 0 = the earliest packet)."""
    earliest = min((p.start_ms for p in tl.phonemes()), default=0)
    ev = [e.start_ms for evs in tl.events_by_seq.values() for e in evs]
    earliest = min([earliest] + ev + [b[0] for b in tl.barriers])
    if earliest < 0 and tl.origin_ts is not None:    # a reordered first packet: move the origin back
        rebase(tl, earliest)
    n = max(1, int(math.ceil(tl.end_ms() / 1000.0 * fps - 1e-9)))
    return render(tl, fps, 0, n, lang)


def rebase(tl: Timeline, delta_ms: int) -> None:
    """Move media time 0 by ``delta_ms`` (every time in the timeline shifts by −delta_ms)."""
    from dataclasses import replace

    assert tl.origin_ts is not None
    tl.origin_ts = (tl.origin_ts + delta_ms) & 0xFFFFFFFF
    tl.phonemes_by_seq = {s: [replace(p, start_ms=p.start_ms - delta_ms) for p in v]
                          for s, v in tl.phonemes_by_seq.items()}
    tl.events_by_seq = {s: [replace(e, start_ms=e.start_ms - delta_ms) for e in v] for s, v in tl.events_by_seq.items()}
    tl.barriers = [(t - delta_ms, s, st) for t, s, st in tl.barriers]
    tl.version += 1


def frame_of(st: FapStream, i: int) -> FapFrame:
    return FapFrame(float(st.times[i]), st.mask[i].copy(), st.values[i].copy(), st.expression[i].copy())
