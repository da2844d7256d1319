"""What a PFAP sender sends, made from TEXT (espeak-ng through the speech pipeline, emoticons, visual prosody)
or from a FAP STREAM (.fap / .fba): a :class:`~.session.Script`.

- :func:`script_from_text`: phonemes with durations (ms), stress and average F0 (an autocorrelation pitch
  estimate on the synthesised audio), the emoticons' expressions as FAPs 69..74 (rise, hold, fall: the envelope
  of :func:`mpeg4fa.speech.lipsync.expression_intensities`) and winks (FAP 19), and the visual-prosody plan
  (:func:`mpeg4fa.prosody.plan`) as FAP events: head movements (FAPs 48–50), blinks (19, 20), brow raises;
- :func:`script_from_stream`: every FAP of a stream as keyframes (Ramer–Douglas–Peucker within ``tolerance``
  FAP units) joined by linear transitions; FAP 2 as the six expression FAPs.  FAP 1 (visemes) is not carried
  (PFAP carries phonemes instead): :func:`script_from_stream` reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ValidationError
from . import packet as P
from .session import FapEvent, PhonemeEvent, Script

#: prosody FAPs sent per level: "full" = head movements, blinks (FAPs 19–22), brow raises (31–38); "lite" =
#: head movements and blinks of the upper lids (19, 20); "none"
PROSODY_LEVELS = ("full", "lite", "none")


@dataclass
class TextSource:
    """:func:`script_from_text`'s result: the ``script``, the synthesised ``speech`` (audio for a player) and
    the seconds synthesis took."""

    script: Script
    speech: object
    synth_s: float


def _f0(samples: np.ndarray, sr: int, a: float, b: float) -> float:
    """Average F0 (Hz) of samples[a s .. b s] by normalised autocorrelation in 60..400 Hz, 0 when unvoiced."""
    x = samples[int(a * sr):int(b * sr)].astype(np.float64)
    if x.size < int(0.03 * sr):
        return 0.0
    x = x - x.mean()
    e = float(np.dot(x, x))
    if e <= 1e-9 * x.size or np.sqrt(e / x.size) < 200:
        return 0.0
    lo, hi = int(sr / 400), min(int(sr / 60), x.size - 1)
    if hi <= lo:
        return 0.0
    spec = np.fft.rfft(x, 2 * x.size)
    ac = np.fft.irfft(spec * np.conj(spec))[:x.size]
    ac = ac / ac[0]
    k = lo + int(np.argmax(ac[lo:hi]))
    return float(sr / k) if ac[k] > 0.45 else 0.0


def _ms(s: float) -> int:
    return int(round(s * 1000.0))


def expression_events(marks, rise: float, hold: float, fall: float, wink_s: float, wink_lid: float) -> list[FapEvent]:
    """FAP events of emoticon marks (:class:`~mpeg4fa.speech.lipsync.ExpressionMark`): FAP 68+expression
    rises to the intensity over ``rise`` s from time − rise/2, holds until time + hold (or the next mark),
    falls over ``fall``; a wink closes FAP 19 and opens it again over ``wink_s``."""
    out: list[FapEvent] = []
    marks = sorted(marks, key=lambda m: m.time)
    for k, m in enumerate(marks):
        nxt = marks[k + 1].time if k + 1 < len(marks) else math.inf
        fap = 68 + m.expression
        t0 = max(0.0, m.time - rise / 2)
        out.append(FapEvent(_ms(t0), fap, int(min(63, m.intensity)), _ms(rise), P.CURVE_SMOOTH))
        nxt_same = next((x.time for x in marks[k + 1:] if x.expression == m.expression), math.inf)
        t_end = min(m.time + hold, nxt)
        if nxt_same - rise / 2 > t_end:
            out.append(FapEvent(_ms(t_end), fap, 0, _ms(fall), P.CURVE_SMOOTH))
        if m.wink:
            half = wink_s / 2
            out.append(FapEvent(_ms(max(0.0, m.time - half)), 19, int(wink_lid), _ms(half), P.CURVE_SMOOTH))
            out.append(FapEvent(_ms(m.time), 19, 0, _ms(half), P.CURVE_SMOOTH))
    return out


def prosody_events(pl, level: str = "lite") -> list[FapEvent]:
    """FAP events of a visual-prosody :class:`~mpeg4fa.prosody.Plan` (documented ranges kept, D10)."""
    from ..prosody.generator import AU_PER_DEG

    if level not in PROSODY_LEVELS:
        raise ValidationError(f"prosody level must be one of {', '.join(PROSODY_LEVELS)}, not {level!r}")
    if level == "none":
        return []
    out: list[FapEvent] = []
    lim = P.AMP_MAX * P.quant_step(48)      # 2047 steps of 170 AU: ±19.9°, beyond the personality's limits

    def amp(deg: float) -> int:
        return int(max(-lim, min(lim, round(deg * AU_PER_DEG))))

    axes = {"x": (48,), "y": (49,), "z": (50,), "xy": (48, 49)}
    for m in pl.movements:
        dur = max(m.end - m.start, 0.02)
        for f in axes.get(m.axis, (48,)):
            a = m.amplitude if f != 49 or m.axis != "xy" else abs(m.amplitude) * m.yaw_sign
            if m.kind == "nod":
                out += [FapEvent(_ms(m.start), f, amp(a), _ms(dur / 2)), FapEvent(_ms(m.start + dur / 2), f, 0, _ms(dur / 2))]
            elif m.kind in ("overshoot", "initial"):
                mm = min(max(m.main, 0.05), 0.95)
                first, second = (a, -m.ratio * a) if m.kind == "overshoot" else (m.down, a)
                t1, t2 = m.start + mm * dur, m.end
                out += [FapEvent(_ms(m.start), f, amp(first), _ms(mm * dur / 2)),
                        FapEvent(_ms(m.start + mm * dur / 2), f, 0, _ms(mm * dur / 2)),
                        FapEvent(_ms(t1), f, amp(second), _ms((t2 - t1) / 2)),
                        FapEvent(_ms((t1 + t2) / 2), f, 0, _ms((t2 - t1) / 2))]
            else:   # swing: rise, hold, return
                out += [FapEvent(_ms(m.start), f, amp(a), _ms(dur)), FapEvent(_ms(m.ret), f, 0, _ms(max(m.ret_s, 0.02)))]
    K = pl.personality["blink"]
    lids = (19, 20) if level == "lite" else (19, 20, 21, 22)
    for s, c, h, o in pl.blinks:
        for f in lids:
            full = K["close_top"] if f in (19, 20) else K["close_bottom"]
            out += [FapEvent(_ms(s), f, int(round(full)), _ms(c)), FapEvent(_ms(s + c + h), f, 0, _ms(o))]
    B = pl.personality["brows"]
    groups = () if level == "lite" else (((31, 32), B["inner"]), ((33, 34), B["middle"]), ((35, 36), B["outer"]),
                                         ((37, 38), B["squeeze"]))
    for s, pk, hold, a in pl.brows:
        for faps, share in groups:
            if not share:
                continue
            for f in faps:
                v = int(max(-900, min(900, round(share * a))))
                out += [FapEvent(_ms(s), f, v, _ms(pk - s)), FapEvent(_ms(hold), f, 0, _ms(B["fall_s"]))]
    return out


def script_from_text(text: str, lang: str = "en", rate: int = 175, expressions: bool = True,
                     prosody: str = "lite", seed: int | None = 0) -> TextSource:
    """Speak ``text`` with espeak-ng (no audio output) and make its :class:`Script` (see module docstring).
    Needs libespeak-ng (MissingDependencyError otherwise)."""
    import time

    from ..prosody import from_speech, plan
    from ..speech.coarticulation import resolve
    from ..speech.espeak import synthesize
    from ..speech.lipsync import EXPR_FALL, EXPR_HOLD, EXPR_RISE, WINK_LID, WINK_S, parse_bookmark
    from ..speech.phonemes import language_files, load_phoneme_set
    from ..speech.say import emoticons_to_ssml, voice_and_language
    from ..speech.timings import Timings

    t0 = time.perf_counter()
    voice, code = voice_and_language(lang)
    pset = load_phoneme_set(code) if code in language_files() else load_phoneme_set(lang)
    ssml, _ = emoticons_to_ssml(text)
    speech = synthesize(ssml, voice=voice, rate=rate, ssml=True, ipa=pset.events == "ipa")
    synth_s = time.perf_counter() - t0
    pros = from_speech(speech, ssml, voice=voice, lang=pset)
    labels = [p[0] for p in pros.phones]
    alphabet = "ipa" if pset.events == "ipa" else "espeak"
    phs = resolve(Timings(labels, np.array([p[1] for p in pros.phones]), np.array([p[2] for p in pros.phones]), alphabet), pset, alphabet)
    events: list[PhonemeEvent] = []
    for (label, a, b, stress), ph in zip(pros.phones, phs):
        start, end = _ms(a), _ms(b)
        if end <= start:
            continue
        name = "_" if ph.is_pause else ph.name
        if name not in P.PHONEME_ID:
            name = next((q.name for q in pset.phonemes.values() if q.viseme == ph.viseme and q.name in P.PHONEME_ID),
                        "_")
        f0 = 0.0 if ph.is_pause or ph.cls in ("fricative", "plosive", "affricate") else _f0(speech.samples,
                                                                                           speech.sample_rate, a, b)
        events.append(PhonemeEvent(start, end - start, name, int(stress) if stress in (0, 1, 2) else 0, f0))
    faps: list[FapEvent] = []
    if expressions:
        assert speech.timings is not None
        marks = [m for m in (parse_bookmark(b) for b in speech.timings.bookmarks) if m is not None]
        faps += expression_events(marks, EXPR_RISE, EXPR_HOLD, EXPR_FALL, WINK_S, WINK_LID)
    if prosody != "none":
        faps += prosody_events(plan(pros, None, seed), prosody)
    else:
        prosody_events(None, prosody)  # validates the level
    faps.sort(key=lambda e: e.start_ms)
    return TextSource(Script(events, faps, _ms(speech.duration)), speech, synth_s)


def _rdp(t: np.ndarray, y: np.ndarray, tol: float) -> list[int]:
    """Indices kept by Ramer–Douglas–Peucker on (t, y) with vertical tolerance ``tol``."""
    keep = {0, t.size - 1}
    stack = [(0, t.size - 1)]
    while stack:
        a, b = stack.pop()
        if b <= a + 1:
            continue
        seg = y[a] + (y[b] - y[a]) * (t[a + 1:b] - t[a]) / max(t[b] - t[a], 1e-12)
        err = np.abs(y[a + 1:b] - seg)
        i = int(np.argmax(err))
        if err[i] > tol:
            m = a + 1 + i
            keep.add(m)
            stack += [(a, m), (m, b)]
    return sorted(keep)


def _keyframes(fap: int, t_ms: np.ndarray, y: np.ndarray, tol: float) -> list[FapEvent]:
    out: list[FapEvent] = []
    idx = _rdp(t_ms.astype(np.float64), y, tol)
    prev = 0
    if y[idx[0]] != 0:
        out.append(FapEvent(int(t_ms[idx[0]]), fap, int(y[idx[0]]), 0, P.CURVE_STEP))
        prev = int(y[idx[0]])
    for a, b in zip(idx, idx[1:]):
        target = int(y[b])
        if target == prev and y[a] == prev:
            continue
        span = int(t_ms[b] - t_ms[a])
        limit = P.MAX_TRANSITION * P.TRANSITION_UNIT_MS
        if span > limit:       # a long ramp: hold, then the last 1260 ms
            out.append(FapEvent(int(t_ms[b]) - limit, fap, target, limit, P.CURVE_LINEAR))
        else:
            out.append(FapEvent(int(t_ms[a]), fap, target, span, P.CURVE_LINEAR))
        prev = target
    return out


def script_from_stream(stream, tolerance: float = 0.5) -> tuple[Script, list[str]]:
    """(Script of a FapStream, notes on what PFAP does not carry).  Low-level values are rounded to the FAP's
    quantisation step; a value beyond 2047 steps is a ValidationError naming the FAP and the frame."""
    from ..fap.stream import FapStream

    s: FapStream = stream
    notes: list[str] = []
    t_ms = np.rint(s.times * 1000.0).astype(np.int64)
    if s.n_frames == 0:
        return Script([], [], 0), notes
    if s.mask[:, 0].any():
        notes.append("FAP 1 (visemes) is not carried by PFAP (phonemes are); it is left out")
    faps: list[FapEvent] = []
    for c in range(2, 68):
        m = s.mask[:, c]
        if not m.any():
            continue
        step = P.quant_step(c + 1)
        y = np.where(m, np.rint(s.values[:, c].astype(np.float64) / step), 0.0)
        bad = (y < P.AMP_MIN) | (y > P.AMP_MAX)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValidationError(f"FAP {c + 1} value {s.values[i, c]:g} at frame {int(s.frame_numbers[i])} is "
                                  f"outside the PFAP amplitude range {P.AMP_MIN * step}..{P.AMP_MAX * step}",
                                  source=s.source)
        y = y * step
        faps += _keyframes(c + 1, t_ms, y, tolerance)
    if s.mask[:, 1].any():
        inten = np.zeros((7, s.n_frames))
        m = s.mask[:, 1]
        ex = s.expression
        for sel, val in ((0, 1), (2, 3)):
            for e in range(1, 7):
                hit = m & (ex[:, sel] == e)
                inten[e, hit] = np.maximum(inten[e, hit], np.clip(ex[hit, val], 0, 63))
        for e in range(1, 7):
            if inten[e].any():
                faps += _keyframes(68 + e, t_ms, inten[e], tolerance)
    faps.sort(key=lambda e: e.start_ms)
    return Script([], faps, int(round(s.duration * 1000))), notes
