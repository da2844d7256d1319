"""Timings -> :class:`~mpeg4fa.fap.stream.FapStream`: the public lip-sync entry points, plus FAP 2
expression bookmarks (emoticons)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..fap.stream import FapStream
from .coarticulation import Coarticulator, prepare
from .phonemes import PhonemeSet, load_phoneme_set
from .timings import Bookmark, Timings

#: emoticon -> (expression number (spec.expression), intensity 0..63, wink)
EMOTICONS: dict[str, tuple[int, int, bool]] = {
    ":-)": (1, 50, False), ":)": (1, 50, False), ":-D": (1, 63, False), ":D": (1, 63, False),
    ";-)": (1, 40, True), ";)": (1, 40, True),
    ":-(": (2, 50, False), ":(": (2, 50, False),
    ">:-(": (3, 50, False), ">:(": (3, 50, False),
    ":-O": (6, 50, False), ":-o": (6, 50, False), ":O": (6, 50, False),
}
EMOTICON_RE = re.compile("|".join(re.escape(k) for k in sorted(EMOTICONS, key=len, reverse=True)))
#: bookmark envelope (seconds): rise to the intensity, hold, fall back to 0
EXPR_RISE, EXPR_HOLD, EXPR_FALL = 0.3, 1.6, 0.6
WINK_S, WINK_LID = 0.35, 900.0
MAX_FRAMES = 10_000_000  # (T, 68) float32 values: 2.7 GB  # FAP 19 close_t_l_eyelid peak (IRISD units) of a wink


@dataclass
class ExpressionMark:
    """A parsed bookmark: expression 1..6 at ``time`` (s) with ``intensity`` (0..63), ``wink``."""

    time: float
    expression: int
    intensity: int
    wink: bool = False


def parse_bookmark(b: Bookmark) -> ExpressionMark | None:
    """``emo:<emoticon>``, ``emo:<expression name or number>[:intensity]`` -> ExpressionMark (else None)."""
    from .. import spec

    name = b.name
    if not name.startswith("emo:"):
        return None
    body = name[4:]
    if body in EMOTICONS:
        e, i, w = EMOTICONS[body]
        return ExpressionMark(b.time, e, i, w)
    parts = body.split(":")
    key, inten = parts[0], int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 50
    names = {x.name: x.number for x in spec.expressions()}
    if key == "wink":
        return ExpressionMark(b.time, 1, min(inten, 63), True)
    if key in names:
        return ExpressionMark(b.time, names[key], min(inten, 63))
    if key.isdigit() and 1 <= int(key) <= 6:
        return ExpressionMark(b.time, int(key), min(inten, 63))
    return None


def _envelope(t: np.ndarray, t0: float, t_end: float) -> np.ndarray:
    """C¹ rise over EXPR_RISE from t0 − EXPR_RISE/2, hold to t_end, fall over EXPR_FALL (values 0..1)."""
    a = t0 - EXPR_RISE / 2
    up = np.clip((t - a) / EXPR_RISE, 0, 1)
    down = np.clip((t_end + EXPR_FALL - t) / EXPR_FALL, 0, 1)
    return np.minimum(up * up * (3 - 2 * up), down * down * (3 - 2 * down))


def expression_intensities(times: np.ndarray, marks: list[ExpressionMark]) -> np.ndarray:
    """(7, T) float64 continuous intensity (0..63) of expressions 0..6 at ``times`` (row 0 unused)."""
    out = np.zeros((7, times.size))
    marks = sorted(marks, key=lambda m: m.time)
    for k, m in enumerate(marks):
        nxt = marks[k + 1].time if k + 1 < len(marks) else math.inf
        out[m.expression] = np.maximum(out[m.expression],
                                       m.intensity * _envelope(times, m.time, min(m.time + EXPR_HOLD, nxt)))
    return out


def apply_expressions(stream: FapStream, marks: list[ExpressionMark], intensities: np.ndarray | None = None) -> None:
    """Write FAP 2 (the two strongest expressions at each frame, as select/intensity pairs) and the wink
    FAPs 19/21.  intensities: (7, T) continuous intensities to use instead of the marks' envelopes (e.g.
    dipped during closures)."""
    if not marks:
        return
    t = stream.times
    inten = expression_intensities(t, marks) if intensities is None else intensities
    order = np.argsort(-inten, axis=0, kind="stable")
    cols = np.arange(t.size)
    i1 = np.rint(inten[order[0], cols]).astype(np.int16)
    i2 = np.rint(inten[order[1], cols]).astype(np.int16)
    stream.expression[:, 0] = np.where(i1 > 0, order[0], 0)
    stream.expression[:, 1] = i1
    stream.expression[:, 2] = np.where(i2 > 0, order[1], 0)
    stream.expression[:, 3] = i2
    stream.mask[:, 1] = True
    winks = [m for m in marks if m.wink]
    if winks:
        lid = np.zeros(t.size)
        for m in winks:
            x = np.clip(1 - np.abs(t - m.time) / (WINK_S / 2), 0, 1)
            lid = np.maximum(lid, x * x * (3 - 2 * x))
        stream.set_fap(19, (WINK_LID * lid).astype(np.float32))
        stream.set_fap(21, (0.2 * WINK_LID * lid).astype(np.float32))


def _expression_closure(eng: Coarticulator, t: np.ndarray, marks: list[ExpressionMark], cal: dict,
                        press: float, max_extra: float) -> tuple[np.ndarray, np.ndarray]:
    """(intensities (7, T), FAP 5 extra (T,)) that keep bilabial closures closed on a calibrated model.

    An expression whose table opens the lips (``cal["expression_gap"]``) is cancelled inside closures by
    raising the lower lip further, through the measured FAP 5 response, by at most ``max_extra`` FAP 5
    units (more distorts the face); what that cannot cancel is removed by dipping the expression's
    intensity under the closure weight (C¹ in time)."""
    from .coarticulation import CLOSURE_BILABIAL

    inten = expression_intensities(t, marks)
    egap = {int(e): (np.asarray(lv, float), np.asarray(g, float)) for e, (lv, g) in cal["expression_gap"].items()}

    def total_gap(x: np.ndarray) -> np.ndarray:
        g = np.zeros(t.size)
        for e, (lv, gp) in egap.items():
            g += np.interp(x[e], lv, gp)
        return np.maximum(g, 0.0)

    if cal.get("fap5_response"):
        lv, rise = (np.asarray(x, np.float64) for x in cal["fap5_response"])
        keep = np.concatenate([[True], np.diff(rise) > 1e-12])
        lv, rise = lv[keep], rise[keep]
    else:
        per = float(cal["fap5_per_unit"])
        lv, rise = np.array([0.0, 3720.0]), np.array([0.0, 3720.0 * per])
    r0 = np.interp(press, lv, rise)
    allowed = np.interp(press + max_extra, lv, rise) - r0
    wb = eng.closure_weight(t, CLOSURE_BILABIAL)
    g = total_gap(inten)
    scale = np.where(g > allowed, allowed / np.maximum(g, 1e-12), 1.0)
    inten = inten * (1.0 - wb * (1.0 - scale))[None, :]
    extra = np.interp(r0 + total_gap(inten), rise, lv) - press
    return inten, np.clip(extra, 0.0, max_extra)


def apply_visemes(stream: FapStream, segs) -> None:
    """FAP 1 per frame (D5): viseme_select1 = viseme of the segment at t, viseme_select2 = that of the
    neighbour on the side t lies (previous before the centre, next after), blend = 63 at the centre falling
    linearly to 32 at the segment's ends (an equal mix at the boundary)."""
    t = stream.times
    vis = np.array([p.viseme for p in segs.phonemes], np.int16)
    k = np.clip(np.searchsorted(segs.end, t, "right"), 0, len(vis) - 1)
    c = (segs.start[k] + segs.end[k]) / 2
    h = np.maximum((segs.end[k] - segs.start[k]) / 2, 1e-9)
    other = np.clip(np.where(t < c, k - 1, k + 1), 0, len(vis) - 1)
    w = 1.0 - 0.5 * np.clip(np.abs(t - c) / h, 0, 1)
    stream.viseme[:, 0] = vis[k]
    stream.viseme[:, 1] = vis[other]
    stream.viseme[:, 2] = np.rint(63 * w).astype(np.int16)
    stream.viseme[:, 3] = 0
    stream.mask[:, 0] = True


def n_frames_for(duration: float, fps: float) -> int:
    """Frames 0..n−1 covering [0, duration): n = ceil(duration × fps), at least 1."""
    return max(1, int(math.ceil(duration * fps - 1e-9)))


def lipsync(timings: Timings, fps: float = 25.0, lang: str | PhonemeSet = "en", alphabet: str | None = None,
            expressions: bool = True, name: str = "mpeg4fa-lipsync", jaw_gain: float | None = None,
            press: float | None = None, visemes: bool = False,
            calibration: dict | None = None) -> FapStream:
    """Low-level FAP stream for ``timings`` at ``fps`` (see :mod:`mpeg4fa.speech.coarticulation`).

    lang: phoneme-set language code (``facedefs/phonemes_<lang>.toml``) or a :class:`PhonemeSet`.
    alphabet: alphabet of the labels (default: the timings' own, detected when ``auto``).
    expressions: turn ``emo:...`` bookmarks into FAP 2 expressions (and winks).
    visemes: also write FAP 1 (viseme pairs and blend, :func:`apply_visemes`), for models that have viseme
    tables; off by default because D5 adds viseme and low-level displacements.
    jaw_gain: how far FAP 3 itself carries FP 2.3 (× P3 × MNS; default from the phoneme set, 0 = the MPEG-4
    open_jaw that leaves the lips alone); press: FAP 5 units beyond lip contact in a closure.
    calibration: the dict of ``mpeg4fa.quality.closure_calibration(model)``: its jaw_gain and press (unless
    given explicitly), and its ``expression_gap`` — how far each expression table opens the lips — which
    closures then cancel too (D5 adds expression and low-level displacements).
    Returns a stream with one frame per 1/fps over the timings' duration; FAPs driven by the phoneme set's
    channels are masked in every frame.
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a finite number > 0, not {fps!r}")
    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    segs = prepare(timings, pset, alphabet)
    n = n_frames_for(segs.duration, fps)
    if n > MAX_FRAMES:
        from ..errors import LimitError

        raise LimitError(f"{segs.duration:g} s at {fps:g} fps is {n} frames; the limit is {MAX_FRAMES}",
                         source=timings.source)
    cal = calibration or {}
    jaw_gain = jaw_gain if jaw_gain is not None else cal.get("jaw_gain")
    press = press if press is not None else cal.get("press")
    eng = Coarticulator(segs, pset, fps=float(fps), n_frames=n, jaw_gain=jaw_gain, press=press)
    stream = FapStream.empty(n, fps, name=name)
    t = stream.times
    marks = [x for x in (parse_bookmark(b) for b in timings.bookmarks) if x is not None] if expressions else []
    extra = inten = None
    if marks and cal.get("expression_gap") and (cal.get("fap5_response") or cal.get("fap5_per_unit", 0) > 0):
        base = float(press if press is not None else pset.param("bilabial", "press", 6.0))
        budget = float(pset.param("bilabial", "max_expression_compensation", 150.0))
        inten, extra = _expression_closure(eng, t, marks, cal, base, budget)
    faps = eng.faps(eng.evaluate(t, closure_extra=extra))
    m = eng.fap_mask()
    stream.values[:, m] = faps[:, m].astype(np.float32)
    stream.mask[:, m] = True
    if visemes:
        apply_visemes(stream, segs)
    if marks:
        apply_expressions(stream, marks, inten)
    return stream


def curves(timings: Timings, times: np.ndarray, lang: str | PhonemeSet = "en",
           alphabet: str | None = None) -> np.ndarray:
    """(len(times), 68) continuous FAP curves at arbitrary sorted ``times`` (s), without frame widening of
    closures: for smoothness checks and resampling."""
    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    eng = Coarticulator(prepare(timings, pset, alphabet), pset, fps=None)
    return eng.faps(eng.evaluate(np.asarray(times, np.float64)))
