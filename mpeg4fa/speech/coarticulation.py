"""Rule-based coarticulation: timed phonemes -> articulatory channels -> low-level FAPs.

Model (all parameters come from the phoneme set, ``facedefs/phonemes*.toml``):

1. **Segments.**  Labels are resolved to phonemes (unknown labels are positioned errors); gaps become
   pauses; diphthongs are split into their parts; the interval [0, duration] is covered.
2. **Targets.**  Each segment has a target and a dominance per channel (jaw, upper/lower lip, stretch,
   corners, protrusion, lower-lip tuck, tongue tip/thrust/body).  Short segments are not over-articulated:
   targets are scaled by ``min(1, d / full_duration) ** short_power``.  **Rounding look-ahead**: a consonant
   followed within its cluster by a rounded vowel takes ``spread`` × that vowel's protrusion/narrowing.
3. **Blend (Cohen–Massaro style).**  Channel value at time t = Σ_j D_j(t) T_j / (ε + Σ_j D_j(t)) with the
   compact C¹ kernel D_j(t) = α_j (1 − x²)², x = (t − c_j)/w_j, |x| < 1, and w_j = half duration +
   ``spread_before`` (t < c_j) or + ``spread_after`` — a convex combination of targets, so no FAP leaves the
   range its targets span (D10 ranges are checked on the targets at load time).
4. **Guaranteed gestures** (dominance rules that no blend can soften).  A closure weight W(t) is 1 on the
   phoneme's interval (widened to the frame nearest its centre when sampled at an fps) and ramps in/out with
   a C¹ smoothstep outside it.  The rules are stated for a lower lip riding on the jaw: the inner-lip gap
   FP 2.2 − 2.3 is jaw − ulip − llip (MNS).  Labiodentals /f v/: llip = jaw + raise (lower lip up to the
   upper teeth), ulip = ``ulip``, tuck = ``tuck``.  Bilabials /p b m/: llip = jaw − ulip + press, so the gap
   is −press on the whole interval: closed whatever the jaw does.
5. **Jaw convention.**  ``jaw_gain`` g says how far FAP 3 itself carries FP 2.3 (g × P3 × MNS).  The
   MPEG-4 text ("open_jaw: vertical jaw displacement, does not affect mouth opening"; faps.csv) and the
   default model give g = 0, the default: FAP 5 = llip − (1 − g) × jaw, i.e. the lower lip drops with
   FAP 5 < 0 for open vowels and FAP 5 = −FAP 4 + press in a closure.  g = 1 is the "lip rides on the jaw"
   convention of some players; :func:`mpeg4fa.quality.closure_calibration` measures g on a model.
6. **FAPs.**  FAP = Σ_channel gain × value (``[channels]``); outer-lip FAPs 51..60 copy their inner pairs
   (D7 inner/outer pairs) when ``outer_lips``.

Everything is vectorised over (segment, frame) pairs inside each kernel's support: cost O(frames × overlap).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import ParseError
from .ipa import is_modifier_label
from .phonemes import Phoneme, PhonemeSet
from .timings import TIME_TOLERANCE, Timings

#: D7 inner/outer lip pairs (inner FAP, outer FAP)
INNER_OUTER = ((4, 51), (5, 52), (6, 53), (7, 54), (8, 55), (9, 56), (10, 57), (11, 58), (12, 59), (13, 60))
CLOSURE_NONE, CLOSURE_BILABIAL, CLOSURE_LABIODENTAL = 0, 1, 2
def _ranges() -> tuple[np.ndarray, np.ndarray]:
    from .. import spec

    lo, hi = np.full(68, -np.inf), np.full(68, np.inf)
    for f in range(3, 69):
        lo[f - 1], hi[f - 1] = spec.fap(f).documented_range
    return lo, hi


_RANGE_LO, _RANGE_HI = _ranges()
#: characters of espeak-ng mnemonics that only modify the phoneme before them
ESPEAK_MODIFIERS = frozenset(";#/-:|,'")
#: espeak-ng's language switch marks in IPA events, e.g. "(en)"
_LANG_SWITCH = re.compile(r"\([A-Za-z-]+\)")


@dataclass(eq=False)
class Segments:
    """Resolved, gap-filled, diphthong-split segments (S of them).

    start, end: (S,) float64 s; targets, dominance: (S, C) float64; closure: (S,) int8 (0 none,
    1 bilabial, 2 labiodental); source_index: (S,) int64 index into the timings (-1 for inserted pauses);
    phonemes: the S phonemes (split parts for diphthongs).
    """

    phonemes: list[Phoneme]
    start: np.ndarray
    end: np.ndarray
    targets: np.ndarray
    dominance: np.ndarray
    closure: np.ndarray
    source_index: np.ndarray
    duration: float


def resolve(timings: Timings, pset: PhonemeSet, alphabet: str | None = None) -> list[Phoneme]:
    """The phoneme of every label (ParseError at the label's position for an unknown one)."""
    alpha = alphabet or timings.alphabet or "auto"
    if alpha == "auto":
        alpha = pset.detect_alphabet(list(dict.fromkeys(timings.labels)))
    cache: dict[str, Phoneme | None] = {}
    out: list = []
    for i, lab in enumerate(timings.labels):
        ph = cache.get(lab, False)
        if ph is False:
            ph = cache[lab] = pset.lookup(lab, alpha)
        if ph is None and ((alpha == "espeak" and lab and set(lab) <= ESPEAK_MODIFIERS)
                           or _LANG_SWITCH.fullmatch(lab) or (alpha in ("ipa", "espeak") and is_modifier_label(lab))):
            # a bare espeak-ng modifier event (';' palatal/hiatus mark...), a bare IPA diacritic ('ʲ') or a
            # language switch ("(en)" in IPA events) continues the previous phoneme
            ph = out[-1] if out else pset.pause
        if ph is None:
            line, col = timings.position(i)
            raise ParseError(f"unknown phoneme {lab!r} in alphabet {alpha} of phoneme set "
                             f"{pset.language!r} ({pset.source}); add it to the phoneme set's table",
                             source=timings.source, line=line, col=col)
        out.append(ph)
    return out


def prepare(timings: Timings, pset: PhonemeSet, alphabet: str | None = None) -> Segments:
    """Steps 1–2 of the module docstring."""
    timings.check()
    phs = resolve(timings, pset, alphabet)
    pause = pset.pause
    seq: list[tuple[Phoneme, float, float, int, float]] = []  # (phoneme, start, end, source, full dur)
    cur = 0.0
    for i, ph in enumerate(phs):
        s, e = float(timings.start[i]), float(timings.end[i])
        if s > cur + TIME_TOLERANCE:
            seq.append((pause, cur, s, -1, s - cur))
        d = e - s
        if ph.split:
            total = sum(share for _, share in ph.split)
            t0 = s
            for part, share in ph.split:
                t1 = t0 + d * share / total
                seq.append((pset.phonemes[part], t0, t1, i, d))
                t0 = t1
        else:
            seq.append((ph, s, e, i, d))
        cur = max(cur, e)
    duration = max(float(timings.duration), cur)
    if duration > cur + TIME_TOLERANCE or not seq:
        seq.append((pause, cur, max(duration, cur + 1e-3), -1, duration - cur))
    C = len(pset.channels)
    S = len(seq)
    start = np.fromiter((x[1] for x in seq), np.float64, S)
    end = np.fromiter((x[2] for x in seq), np.float64, S)
    src = np.fromiter((x[3] for x in seq), np.int64, S)
    full = np.fromiter((x[4] for x in seq), np.float64, S)
    plist = [x[0] for x in seq]
    # per-phoneme arrays, gathered by index (fast for long inputs)
    table = list(dict.fromkeys(plist))          # identity-hashed phonemes, first-use order
    uniq = {id(p): k for k, p in enumerate(table)}
    pidx = np.fromiter((uniq[id(p)] for p in plist), np.int64, S)
    T = np.stack([p.targets for p in table]).reshape(len(table), C)[pidx].copy()
    D = np.stack([p.dominance for p in table]).reshape(len(table), C)[pidx].copy()
    closure = np.array([CLOSURE_BILABIAL if p.closure == "bilabial" else
                        CLOSURE_LABIODENTAL if p.closure == "labiodental" else CLOSURE_NONE for p in table],
                       np.int8)[pidx]
    vowel = np.array([p.is_vowel for p in table])[pidx]
    is_pause = np.array([p.is_pause for p in table])[pidx]
    rounded = np.array([p.rounded for p in table])[pidx]

    # short phonemes are not over-articulated
    full_d = float(pset.param("engine", "full_duration", 0.09))
    power = float(pset.param("engine", "short_power", 0.6))
    gain = np.minimum(1.0, np.maximum(full, 0.0) / full_d) ** power
    T *= gain[:, None]

    # rounding look-ahead: consonant -> next vowel in the same cluster (no pause in between)
    ch = {c: k for k, c in enumerate(pset.channels)}
    if "protrude" in ch:
        look = float(pset.param("rounding", "lookahead", 0.35))
        spread = float(pset.param("rounding", "spread", 0.8))
        stop = vowel | is_pause
        nxt = np.where(stop, np.arange(S), S)
        nxt = np.minimum.accumulate(nxt[::-1])[::-1]          # index of the next vowel/pause at or after
        cons = ~stop
        valid = cons & (nxt < S)
        j = np.where(valid, nxt, 0)
        valid &= vowel[j] & rounded[j] & (start[j] - start <= look)
        pr, st = ch["protrude"], ch.get("stretch")
        T[valid, pr] = np.maximum(T[valid, pr], spread * T[j[valid], pr])
        if st is not None:
            T[valid, st] = np.minimum(T[valid, st], spread * T[j[valid], st])
    return Segments(plist, start, end, T, D, closure, src, duration)


def _smoothstep(x: np.ndarray) -> np.ndarray:
    """C¹ ramp 3x² − 2x³ on [0, 1], clamped."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _pairs(t: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(segment index, time index) of every time t[i] (sorted) with lo[j] <= t[i] <= hi[j]."""
    a = np.searchsorted(t, lo, "left")
    b = np.searchsorted(t, hi, "right")
    n = np.maximum(b - a, 0)
    seg = np.repeat(np.arange(lo.size), n)
    off = np.cumsum(n) - n
    ti = a[seg] + (np.arange(seg.size) - off[seg])
    return seg, ti


class Coarticulator:
    """Continuous channel curves of one :class:`Segments` (evaluate at any sorted times).

    ``fps``: when given, each guaranteed closure also covers the frame nearest its centre (among frames
    0..n_frames−1), so that a phoneme shorter than a frame still shows its closure in the sampled stream.
    ``jaw_gain``: how far FAP 3 carries FP 2.3, in FAP 5 units per FAP 3 unit (default
    ``[rules.bilabial].jaw_gain``, 0;
    :func:`mpeg4fa.quality.closure_calibration` measures it on a model); ``press``: FAP 5 units the lower
    lip goes beyond contact in a closure (default ``[rules.bilabial].press``).
    """

    def __init__(self, segments: Segments, pset: PhonemeSet, fps: float | None = None,
                 n_frames: int | None = None, jaw_gain: float | None = None,
                 press: float | None = None) -> None:
        self.seg, self.pset, self.fps = segments, pset, fps
        g = pset.param
        self.jaw_gain = float(jaw_gain if jaw_gain is not None else g("bilabial", "jaw_gain", 0.0))
        self.press = float(press if press is not None else g("bilabial", "press", 6.0))
        s, e = segments.start, segments.end
        lead = float(g("engine", "lead", 0.0))
        self.center = (s + e) / 2.0 - lead
        half = (e - s) / 2.0
        self.w_before = half + float(g("engine", "spread_before", 0.09))
        self.w_after = half + float(g("engine", "spread_after", 0.07))
        self.eps = float(g("engine", "rest_dominance", 0.002))
        self.ch = {c: k for k, c in enumerate(pset.channels)}
        self._closures = {}
        for kind, rule in ((CLOSURE_BILABIAL, "bilabial"), (CLOSURE_LABIODENTAL, "labiodental")):
            idx = np.flatnonzero(segments.closure == kind)
            ps, pe = s[idx].copy(), e[idx].copy()
            if fps:
                x = (ps + pe) / 2.0 * fps
                k_lo, k_hi = np.ceil(x - 0.5 - 1e-6), np.floor(x + 0.5 + 1e-6)  # both frames at a tie
                if n_frames is not None:
                    k_lo, k_hi = (np.clip(k, 0, max(n_frames - 1, 0)) for k in (k_lo, k_hi))
                ps, pe = np.minimum(ps, k_lo / fps), np.maximum(pe, k_hi / fps)
            # merge consecutive segments of the same kind (e.g. "m b") into one gesture; each member has
            # been widened to its own nearest frame first
            if idx.size:
                brk = np.flatnonzero(np.diff(idx) != 1) + 1
                heads = np.concatenate([[0], brk])
                first = idx[heads]
                last = np.concatenate([idx[brk - 1], [idx[-1]]])
                ps, pe = np.minimum.reduceat(ps, heads), np.maximum.reduceat(pe, heads)
            else:
                first = last = idx
            ramp = float(g(rule, "ramp", 0.06))
            # a ramp may take half of a speech neighbour, or all of its length into a pause (lips at rest
            # close early and open late)
            dur = e - s
            is_pause = np.array([p.is_pause for p in segments.phonemes], bool)
            pi, ni = np.maximum(first - 1, 0), np.minimum(last + 1, s.size - 1)
            prev_d = np.where(first > 0, np.where(is_pause[pi], 2 * ramp, dur[pi]), ramp * 2)
            next_d = np.where(last + 1 < s.size, np.where(is_pause[ni], 2 * ramp, dur[ni]), ramp * 2)
            r_in = np.maximum(np.minimum(ramp, 0.5 * prev_d), 1e-3)
            r_out = np.maximum(np.minimum(ramp, 0.5 * next_d), 1e-3)
            self._closures[kind] = (ps, pe, r_in, r_out)

    def closure_weight(self, t: np.ndarray, kind: int) -> np.ndarray:
        """(T,) weight in [0, 1] of the guaranteed gesture ``kind``: 1 on its intervals, C¹ ramps outside."""
        ps, pe, r_in, r_out = self._closures[kind]
        keep = np.ones(t.size)
        if ps.size == 0:
            return 1.0 - keep
        seg, ti = _pairs(t, ps - r_in, pe + r_out)
        tt = t[ti]
        w = np.where(tt < ps[seg], _smoothstep((tt - (ps[seg] - r_in[seg])) / r_in[seg]),
                     np.where(tt > pe[seg], _smoothstep((pe[seg] + r_out[seg] - tt) / r_out[seg]), 1.0))
        # W = 1 − Π (1 − w_j): C¹, and exactly 1 wherever any gesture is complete
        one_minus = np.ones(t.size)
        np.multiply.at(one_minus, ti, 1.0 - w)
        return 1.0 - one_minus

    def blend(self, t: np.ndarray) -> np.ndarray:
        """(T, C) dominance-blended channel values (step 3) at sorted times ``t`` (s)."""
        seg, ti = _pairs(t, self.center - self.w_before, self.center + self.w_after)
        dt = t[ti] - self.center[seg]
        x = dt / np.where(dt < 0, self.w_before[seg], self.w_after[seg])
        k = np.clip(1.0 - x * x, 0.0, None) ** 2
        C = len(self.pset.channels)
        out = np.empty((t.size, C))
        for c in range(C):
            d = self.seg.dominance[seg, c] * k
            num = np.bincount(ti, d * self.seg.targets[seg, c], minlength=t.size)
            den = np.bincount(ti, d, minlength=t.size)
            out[:, c] = num / (den + self.eps)
        return out

    def evaluate(self, t: np.ndarray, closure_extra: np.ndarray | None = None) -> np.ndarray:
        """(T, C) final channel values (steps 3–5) at sorted times ``t`` (s).

        closure_extra: (T,) FAP 5 units added to the lower lip inside bilabial closures (to cancel what
        other tables, e.g. expressions, do to the lips at that time)."""
        t = np.asarray(t, np.float64)
        v = self.blend(t)
        ch, g = self.ch, self.pset.param
        jaw = v[:, ch["jaw"]] if "jaw" in ch else np.zeros(t.size)
        if {"ulip", "llip"} <= set(ch):
            # Rules are written for a lower lip that rides on the jaw (channel llip is relative to the
            # jaw-carried position); the jaw_gain conversion below maps that onto the model's convention.
            ul, ll = ch["ulip"], ch["llip"]
            wf = self.closure_weight(t, CLOSURE_LABIODENTAL)
            if wf.any():
                v[:, ul] = (1 - wf) * v[:, ul] + wf * float(g("labiodental", "ulip", -40.0))
                v[:, ll] = (1 - wf) * v[:, ll] + wf * (jaw + float(g("labiodental", "raise", 40.0)))
                if "tuck" in ch:
                    tk = ch["tuck"]
                    v[:, tk] = (1 - wf) * v[:, tk] + wf * float(g("labiodental", "tuck", 120.0))
            wb = self.closure_weight(t, CLOSURE_BILABIAL)
            if wb.any():
                closed = jaw - v[:, ul] + self.press
                if closure_extra is not None:
                    # a model calibration's compensation stops at FAP 5's documented range (D10); the
                    # blends themselves are convex combinations of targets checked at load time
                    closed = np.minimum(closed + np.asarray(closure_extra, np.float64),
                                        _RANGE_HI[4] + (1.0 - self.jaw_gain) * jaw)
                v[:, ll] = (1 - wb) * v[:, ll] + wb * closed
            # FAP 3 carries FP 2.3 down by jaw_gain × P3 × MNS: FAP 5 supplies the rest of the jaw's pull,
            # so the inner-lip gap jaw − ulip − llip (MNS) is the same for every jaw_gain
            v[:, ll] -= (1.0 - self.jaw_gain) * jaw
        return v

    def faps(self, channels: np.ndarray) -> np.ndarray:
        """(T, 68) FAP values (column i = FAP i+1) from (T, C) channel values (step 5)."""
        out = channels @ self.pset.channel_matrix
        if self.pset.param("engine", "outer_lips", True):
            for i, o in INNER_OUTER:
                if not self.pset.channel_matrix[:, o - 1].any():
                    out[:, o - 1] = out[:, i - 1]
        return out

    def fap_mask(self) -> np.ndarray:
        """(68,) bool: the FAPs this engine drives."""
        m = (self.pset.channel_matrix != 0).any(axis=0)
        if self.pset.param("engine", "outer_lips", True):
            for i, o in INNER_OUTER:
                m[o - 1] |= m[i - 1]
        return m


def mouth_opening(values: np.ndarray, jaw_gain: float = 0.0) -> np.ndarray:
    """(T,) inner-lip gap at the midline in MNS units from (T, 68) FAP values: jaw_gain·FAP3 − FAP4 − FAP5
    (FAP 4 moves FP 2.2 down, FAP 5 moves 2.3 up; FAP 3 carries 2.3 down by jaw_gain × P3 — 0 by the
    MPEG-4 definition of open_jaw).  ≤ 0 means closed."""
    v = np.asarray(values, np.float64)
    return jaw_gain * v[:, 2] - v[:, 3] - v[:, 4]
