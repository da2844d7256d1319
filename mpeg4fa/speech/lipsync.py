"""Timings -> :class:`~mpeg4fa.fap.stream.FapStream`: the public lip-sync entry points, plus FAP 2
expression bookmarks (emoticons)."""

from __future__ import annotations

import functools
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
        for f, v in ((19, WINK_LID * lid), (21, 0.2 * WINK_LID * lid)):   # on top of what closures carry
            base = np.where(stream.mask[:, f - 1], stream.values[:, f - 1], 0.0)
            stream.set_fap(f, (base + v).astype(np.float32))


def _expression_closure(eng: Coarticulator, t: np.ndarray, inten: np.ndarray, cal: dict,
                        press: float | np.ndarray, max_extra: float) -> tuple[np.ndarray, np.ndarray]:
    """(intensities (7, T), FAP 5 extra (T,)) that keep bilabial closures closed on a calibrated model, from
    the marks' intensities ``inten`` (7, T) (:func:`expression_intensities`).

    An expression whose table opens the lips (``cal["expression_gap"]``) is cancelled inside closures by
    raising the lower lip further, by at most ``max_extra`` FAP 5 units (more distorts the face), through the
    measured FAP 5 response ``cal["fap5_response"]``: how much FAP 5 closes the inner-lip gap (monotone; a
    lower lip that pushes the upper lip ahead beyond contact closes no more there, a plateau).  ``press``:
    the FAP 5 value the closure itself already sends (FAP units, a number or (T,) per frame), so the
    compensation is what FAP 5 really closes between ``press`` and ``press + max_extra``: nothing where the
    closure is on the plateau already.  What that cannot cancel is removed by dipping the expression's
    intensity under the closure weight (C¹ in time)."""
    from .coarticulation import CLOSURE_BILABIAL

    egap = {int(e): (np.asarray(lv, float), np.asarray(g, float)) for e, (lv, g) in cal["expression_gap"].items()}

    def total_gap(x: np.ndarray) -> np.ndarray:
        g = np.zeros(t.size)
        for e, (lv, gp) in egap.items():
            g += np.interp(x[e], lv, gp)
        return np.maximum(g, 0.0)

    if cal.get("fap5_response"):
        lv, rise = (np.asarray(x, np.float64) for x in cal["fap5_response"])
        rise = np.maximum.accumulate(rise)
    else:
        per = float(cal["fap5_per_unit"])
        lv, rise = np.array([0.0, 3720.0]), np.array([0.0, 3720.0 * per])
    base = np.broadcast_to(np.asarray(press, np.float64), t.shape)
    r0 = np.interp(base, lv, rise)
    r_hi = np.interp(base + max_extra, lv, rise)
    allowed = r_hi - r0
    # the inverse: the first FAP 5 value that reaches each closing (a plateau maps to its start), capped at
    # what base + max_extra closes, so no compensation reaches across a plateau to a later rise
    keep = np.concatenate([[True], np.diff(rise) > 1e-12])
    ilv, irise = lv[keep], rise[keep]
    wb = eng.closure_weight(t, CLOSURE_BILABIAL)
    g = total_gap(inten)
    scale = np.where(g > allowed, allowed / np.maximum(g, 1e-12), 1.0)
    inten = inten * (1.0 - wb * (1.0 - scale))[None, :]
    extra = np.interp(np.minimum(r0 + total_gap(inten), r_hi), irise, ilv) - base
    return inten, np.clip(extra, 0.0, max_extra)


#: the FAPs that open the lips (jaw, vertical mid-lip motion of both contours): what a closure cannot keep of
#: an expression; the rest of it (mouth corners, cheeks, eyelids, brows) is carried on through the closure
LIP_OPENING_FAPS = frozenset({3, 4, 5, 8, 9, 10, 11, 51, 52, 55, 56, 57, 58})


def closure_carry(original: np.ndarray, dipped: np.ndarray, lowlevel: dict[int, dict[int, float]]) -> np.ndarray:
    """(T, 68) low-level FAP values that carry on the part of each expression a closure dipped.

    original, dipped: (7, T) expression intensities (0..63) before and after :func:`_expression_closure`;
    lowlevel: {expression: {fap_id: value}}, the expressions' low-level definitions at intensity 63
    (``facedefs/highlevel.toml``, :func:`mpeg4fa.authoring.recipes.load_highlevel`).  Per frame, each
    expression's dip (original − dipped) / 63 times its low-level values, without the lip-opening FAPs
    (:data:`LIP_OPENING_FAPS`): a smile keeps its corners, cheeks and eyes while the lips close, instead of
    flickering off inside every /p b m/."""
    out = np.zeros((original.shape[1], 68))
    dip = np.clip(np.asarray(original, float) - np.asarray(dipped, float), 0.0, None) / 63.0
    for e, vals in lowlevel.items():
        if not 1 <= e < dip.shape[0] or not dip[e].any():
            continue
        for f, v in vals.items():
            if f not in LIP_OPENING_FAPS:
                out[:, f - 1] += dip[e] * v
    return out


@functools.lru_cache(maxsize=1)
def _expression_definitions() -> dict[int, dict[int, float]]:
    """The expressions' low-level definitions (``facedefs/highlevel.toml``), read once per process (read-only
    for :func:`closure_carry`)."""
    from ..authoring.recipes import load_highlevel

    return load_highlevel()[1]


#: half-width (FAP units) of the C¹ ramp that starts handing a closure's lower-lip excess to the upper lip
TRANSFER_RAMP = 4.0


def _soft_excess(x: np.ndarray, h: float) -> np.ndarray:
    """C¹ ramp: 0 for x ≤ −h, x for x ≥ h, a parabola between (so it never hands over less than max(x, 0))."""
    y = np.clip(x + h, 0.0, None)
    return np.where(y < 2 * h, y * y / (4 * h), y - h)


def plateau_start(response: tuple, frac: float = 0.05) -> float:
    """The first value (FAP units) of a gap response (:func:`gap_response`) beyond which it stops growing
    (slope below ``frac`` × its initial slope): where the lip reaches the other one and pushes it ahead;
    ``inf`` when it keeps closing over the whole range (tables that let the lips cross)."""
    lv, rise = (np.asarray(x, np.float64) for x in response)
    if lv.size < 2:
        return math.inf
    slope = np.diff(rise) / np.maximum(np.diff(lv), 1e-12)
    s0 = slope[0]
    if not s0 > 0:
        return float(lv[0])
    flat = np.nonzero(slope < frac * s0)[0]
    return float(lv[flat[0]]) if flat.size else math.inf


def _lip_transfer(eng: Coarticulator, t: np.ndarray, v: np.ndarray, cal: dict) -> None:
    """Inside bilabial closures, hand what the lower lip cannot close to the upper lip (in place on the
    channels ``v`` (T, C)).

    The closure sets ``llip`` (FAP 5 and its group) to the jaw's pull minus ``ulip`` plus ``press``: when the
    upper lip is raised or the jaw open, that goes beyond where the calibrated lower lip stops closing the gap
    (``plateau_start`` of ``cal["fap5_response"]``: on a model whose lower lip pushes the upper lip ahead
    beyond contact, more FAP 5 only pushes both lips up, and the pushes of one lip's FAPs add up).  The excess
    beyond that value goes to ``ulip`` instead (FAP 4 lowers the upper lip by as much, scaled by the two
    responses' initial slopes, up to where the upper lip stops closing in turn), weighted by the closure
    weight through a C¹ ramp: the same gap closed, no lips pushed for nothing."""
    from .coarticulation import CLOSURE_BILABIAL

    ch = eng.ch
    if not cal.get("fap5_response") or not cal.get("fap4_response") or not {"ulip", "llip"} <= set(ch):
        return
    p5, p4 = plateau_start(cal["fap5_response"]), plateau_start(cal["fap4_response"])
    if not math.isfinite(p5):
        return
    k5 = np.asarray(cal["fap5_response"][1], float)[1] / max(float(cal["fap5_response"][0][1]), 1e-12)
    k4 = np.asarray(cal["fap4_response"][1], float)[1] / max(float(cal["fap4_response"][0][1]), 1e-12)
    if not (k5 > 0 and k4 > 0):
        return
    wb = eng.closure_weight(t, CLOSURE_BILABIAL)
    ul, ll = ch["ulip"], ch["llip"]
    moved = wb * _soft_excess(v[:, ll] - p5, TRANSFER_RAMP)
    room = np.maximum(p4 - v[:, ul], 0.0) if math.isfinite(p4) else np.inf
    give = np.minimum(moved * (k5 / k4), room)
    v[:, ll] -= give * (k4 / k5)
    v[:, ul] += give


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
            calibration: dict | None = None, carry: bool = True) -> FapStream:
    """Low-level FAP stream for ``timings`` at ``fps`` (see :mod:`mpeg4fa.speech.coarticulation`).

    lang: phoneme-set language code (``facedefs/phonemes_<lang>.toml``) or a :class:`PhonemeSet`.
    alphabet: alphabet of the labels (default: the timings' own, detected when ``auto``).
    expressions: turn ``emo:...`` bookmarks into FAP 2 expressions (and winks).
    visemes: also write FAP 1 (viseme pairs and blend, :func:`apply_visemes`), for models that have viseme
    tables; off by default because D5 adds viseme and low-level displacements.
    jaw_gain: how far FAP 3 itself carries FP 2.3 (× P3 × MNS; default from the phoneme set, 0 = the MPEG-4
    open_jaw that leaves the lips alone); press: FAP 5 units beyond lip contact in a closure.
    calibration: the dict of ``mpeg4fa.quality.closure_calibration(model)``: its jaw_gain and press (unless
    given explicitly); its gap-closing responses ``fap5_response`` / ``fap4_response``: inside closures the
    lower lip is asked no more than it can close (where it pushes the upper lip ahead), the upper lip
    closes the rest (:func:`_lip_transfer`); and its ``expression_gap`` — how far each expression table opens
    the lips — which closures then cancel too (D5 adds expression and low-level displacements): with FAP 5
    as far as it still closes, the rest by dipping the expression inside the closure
    (:func:`_expression_closure`).  carry: what a closure dips of an expression is carried on by the
    expression's low-level definition without its lip-opening FAPs (:func:`closure_carry`): the smile stays.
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
    inten = original = None
    v = eng.evaluate(t)
    _lip_transfer(eng, t, v, cal)
    if marks and cal.get("expression_gap") and (cal.get("fap5_response") or cal.get("fap5_per_unit", 0) > 0):
        # the FAP 5 each closure sends by itself (press beyond contact, the jaw's pull, the upper lip's
        # motion, after the hand-over to the upper lip): the compensation starts from there on the response
        base = eng.faps(v)[:, 4]
        budget = float(pset.param("bilabial", "max_expression_compensation", 150.0))
        original = expression_intensities(t, marks)
        inten, extra = _expression_closure(eng, t, original, cal, base, budget)
        v = eng.evaluate(t, closure_extra=extra)
        _lip_transfer(eng, t, v, cal)
    faps = eng.faps(v)
    m = eng.fap_mask()
    if inten is not None and original is not None and carry:
        add = closure_carry(original, inten, _expression_definitions())
        used = np.abs(add).max(axis=0) > 0
        faps = faps + add
        m = m | used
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
