"""Automatic lip-sync measures (the paper's): bilabial closure, rounded-vowel protrusion, labiodental
tuck, turning points and jerk of the mouth opening, FAP ranges — on FAP curves, and on decoded meshes.

FAP-level mouth opening (MNS units): gap = jaw_gain·FAP3 − FAP4 − FAP5 (FAP 4 moves FP 2.2 down, FAP 5
moves 2.3 up; FAP 3 carries 2.3 by jaw_gain × P3, 0 by the MPEG-4 definition of open_jaw and the phoneme
set's default; the neutral lips touch, MPEG4-FBA.md §4.3).  A frame is
"closed" when gap ≤ ``closure_bound``.  Inside a phoneme means: the frames with start ≤ t ≤ end, or the
frame nearest its centre when no frame falls inside (phonemes shorter than a frame).

Mesh level (:func:`mesh_lip_gap`): the y distance between the upper and lower inner-lip vertices at
FP 2.2 / 2.3 of a decoded :class:`~mpeg4fa.animate.animation.Animation`; the bound is
``closure_bound`` × MNS in model units (20 MNS counts = 2 % of the mouth–nose separation MNS0).
:func:`closure_calibration` measures on that gap what the lip-sync engine needs: how far FAP 3 opens it,
the neutral gap, how much the lower-lip (FAP 5) and upper-lip (FAP 4) channels close it (:func:`gap_response`,
with a plateau where one lip pushes the other ahead, :func:`plateau_start`), and how far each expression
opens it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..fap.stream import FapStream
from ..speech.coarticulation import mouth_opening, resolve
from ..speech.lipsync import plateau_start  # noqa: F401  (re-exported; the lip-sync engine reads it)
from ..speech.phonemes import PhonemeSet, load_phoneme_set
from ..speech.timings import Timings


def interval_frames(times: np.ndarray, start: float, end: float) -> np.ndarray:
    """Frame indices with start ≤ t ≤ end, or the frame nearest the centre when none is inside."""
    a = int(np.searchsorted(times, start - 1e-9, "left"))
    b = int(np.searchsorted(times, end + 1e-9, "right"))
    if b > a:
        return np.arange(a, b)
    if times.size == 0:
        return np.arange(0)
    c = (start + end) / 2
    k = int(np.clip(np.searchsorted(times, c), 1, times.size - 1)) if times.size > 1 else 0
    if times.size > 1 and abs(times[k - 1] - c) <= abs(times[k] - c):
        k -= 1
    return np.array([k])


def filled_values(stream: FapStream) -> np.ndarray:
    """(T, 68) float64 FAP values with untransmitted ones held (D6 ``"hold"``)."""
    try:
        from ..animate.values import fill

        return np.asarray(fill(stream.mask, stream.values, stream.frame_numbers, "hold"), np.float64)
    except ImportError:  # pragma: no cover - decoder package absent
        return np.where(stream.mask, stream.values, 0).astype(np.float64)


def turning_points(x: np.ndarray, tol: float = 0.5) -> int:
    """Number of local extrema of ``x`` (sign changes of the slope, steps smaller than ``tol`` ignored)."""
    d = np.diff(np.asarray(x, np.float64))
    d = d[np.abs(d) >= tol]
    if d.size < 2:
        return 0
    return int(np.count_nonzero(np.sign(d[1:]) != np.sign(d[:-1])))


def jerk(x: np.ndarray, fps: float) -> tuple[float, float]:
    """(RMS, max |.|) of the third derivative of ``x`` (units of x per s³) by finite differences."""
    x = np.asarray(x, np.float64)
    if x.size < 4:
        return 0.0, 0.0
    j = np.diff(x, 3) * fps ** 3
    return float(np.sqrt(np.mean(j * j))), float(np.max(np.abs(j)))


def range_violations(stream: FapStream) -> list[dict[str, Any]]:
    """Masked low-level values outside their documented range (D10), one entry per FAP."""
    from .. import spec

    out = []
    for f in range(3, 69):
        m = stream.mask[:, f - 1]
        if not m.any():
            continue
        lo, hi = spec.fap(f).documented_range
        v = stream.values[m, f - 1]
        bad = (v < lo) | (v > hi)
        if bad.any():
            out.append({"fap": f, "count": int(bad.sum()), "min": float(v.min()), "max": float(v.max()),
                        "range": [lo, hi]})
    return out


def lipsync_quality(stream: FapStream, timings: Timings, lang: str | PhonemeSet = "en",
                    alphabet: str | None = None, closure_bound: float | None = None,
                    protrusion_bound: float | None = None, jaw_gain: float | None = None) -> dict[str, Any]:
    """The automatic measures of ``stream`` against ``timings`` (dict, JSON-ready).

    Keys: ``bilabial`` / ``rounded`` / ``labiodental`` ({count, ok, share, failures: [{label, start, end,
    value}]}), ``turning_points`` and ``turning_points_per_s`` of the mouth opening, ``jerk_rms`` and
    ``jerk_max`` (MNS/s³), ``mouth_opening`` {min, max, mean} (MNS), ``range_violations``, and the bounds used.
    """
    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    cb = float(closure_bound if closure_bound is not None else pset.param("quality", "closure_bound", 20.0))
    pb = float(protrusion_bound if protrusion_bound is not None else pset.param("rounding", "protrusion_bound", 60.0))
    jg = float(jaw_gain if jaw_gain is not None else pset.param("bilabial", "jaw_gain", 0.0))
    raise_ = float(pset.param("labiodental", "raise", 40.0))
    phs = resolve(timings, pset, alphabet)
    v = filled_values(stream)
    times = stream.times
    gap = mouth_opening(v, jg)

    def measure(pred, value_fn, ok_fn) -> dict[str, Any]:
        res: dict[str, Any] = {"count": 0, "ok": 0, "failures": []}
        for i, ph in enumerate(phs):
            if not pred(ph):
                continue
            fr = interval_frames(times, float(timings.start[i]), float(timings.end[i]))
            if fr.size == 0:
                continue
            val = value_fn(fr)
            res["count"] += 1
            if ok_fn(val):
                res["ok"] += 1
            else:
                line, col = timings.position(i)
                res["failures"].append({"label": timings.labels[i], "start": float(timings.start[i]),
                                        "end": float(timings.end[i]), "value": val, "line": line})
        res["share"] = res["ok"] / res["count"] if res["count"] else math.nan
        return res

    bil = measure(lambda p: p.closure == "bilabial", lambda fr: float(gap[fr].min()), lambda x: x <= cb)
    rnd = measure(lambda p: p.is_vowel and p.rounded, lambda fr: float(v[fr, 16].max()), lambda x: x >= pb)
    lab = measure(lambda p: p.closure == "labiodental",
                  lambda fr: float((v[fr, 4] - jg * v[fr, 2]).max()), lambda x: x >= 0.5 * raise_)
    jr, jm = jerk(gap, stream.fps)
    tp = turning_points(gap)
    dur = max(stream.duration, 1e-9)
    return {
        "frames": stream.n_frames, "fps": stream.fps, "duration_s": stream.duration,
        "bilabial": bil, "rounded": rnd, "labiodental": lab,
        "turning_points": tp, "turning_points_per_s": tp / dur,
        "jerk_rms": jr, "jerk_max": jm,
        "mouth_opening": {"min": float(gap.min()) if gap.size else 0.0, "max": float(gap.max()) if gap.size else 0.0,
                          "mean": float(gap.mean()) if gap.size else 0.0},
        "range_violations": range_violations(stream),
        "bounds": {"closure_bound_mns": cb, "protrusion_bound_mns": pb, "jaw_gain": jg},
    }


# ------------------------------------------------------------------------------------------------------------
# mesh level
def _probe(model, fap_values: dict[int, float]):
    from ..animate import decode

    s = FapStream.empty(2, 25.0)
    for f, val in fap_values.items():
        s.set_fap(f, np.array([0.0, val], np.float32))
    return decode(model, s, exact=False)


def lip_vertices(model, probe: float = 20.0) -> dict[str, tuple[int, int]]:
    """(mesh index, vertex index) of the upper and lower inner-lip vertices at FP 2.2 / 2.3.

    In the neutral face the lips touch, so position alone cannot tell them apart: among the vertices within
    0.1 × MW0 of the feature point, the one that FAP 4 moves down most is the upper lip, the one that FAP 5
    moves up most the lower lip, at a small probe value ``probe`` (FAP units): small enough that the lip
    moves freely, before it reaches the other lip and pushes it ahead (the default model's lip FAPs press
    from 24 units on, ``press_from`` in ``facedefs/faps.toml``; beyond, the pushed lip moves too).  At such a
    value a whole patch of the lip often moves by the same amount: among the vertices within 0.01 % of the
    largest motion, the one nearest the feature point."""
    from ..errors import ValidationError
    from .. import spec

    fp = model.feature_points
    mw0 = float(model.fapu.get("MW0", math.nan))
    radius = 0.1 * mw0 if math.isfinite(mw0) and mw0 > 0 else math.inf
    out = {}
    for key, fap_id, label, sign in (("upper", 4, "2.2", -1.0), ("lower", 5, "2.3", 1.0)):
        p = fp[spec.fdp_index(label)]
        if not np.isfinite(p).all():
            raise ValidationError(f"the model has no feature point {label}")
        anim = _probe(model, {fap_id: probe})
        cands = []                                   # (mesh, vertex, rise, distance to the point)
        for m, mesh in enumerate(anim.meshes):
            pts0 = mesh.points[0].astype(np.float64)
            dy = sign * (mesh.points[1, :, 1].astype(np.float64) - pts0[:, 1])
            dist = np.linalg.norm(pts0 - p, axis=1)
            near = np.nonzero((dist <= radius) & (dy > 0))[0]
            cands += [(m, int(k), float(dy[k]), float(dist[k])) for k in near]
        if not cands:
            raise ValidationError(f"FAP {fap_id} moves no vertex near FP {label}: cannot measure the lips")
        top = max(c[2] for c in cands)
        m, k, _, _ = min((c for c in cands if c[2] >= top * (1.0 - 1e-4)), key=lambda c: (c[3], c[0], c[1]))
        out[key] = (m, k)
    return out


def mesh_lip_gap(animation, verts: dict[str, tuple[int, int]]) -> np.ndarray:
    """(T,) y(upper) − y(lower) of the inner-lip vertices (model units; ≤ 0 means closed or pressed)."""
    (mu, ku), (ml, kl) = verts["upper"], verts["lower"]
    return (animation.meshes[mu].points[:, ku, 1].astype(np.float64)
            - animation.meshes[ml].points[:, kl, 1].astype(np.float64))


#: FAP values (FAP units) at which :func:`closure_calibration` samples the gap-closing responses: dense
#: where lips meet and press (a few tens of units), coarse up to FAP 5's documented range
RESPONSE_LEVELS = (0, 4, 8, 12, 16, 20, 24, 28, 32, 40, 48, 56, 64, 80, 100, 125, 150, 175, 200, 250, 300, 400,
                   600, 800, 1200, 1600, 2400, 3200, 3720)


def channel_faps(pset: PhonemeSet, channel: str) -> list[int]:
    """The FAPs the phoneme set's ``channel`` (``"llip"``, ``"ulip"``) drives, with the outer-contour copies
    the engine adds (``[engine] outer_lips``): FAP 5 comes with 10, 11, 52, 57, 58 in ``en``."""
    from ..speech.coarticulation import INNER_OUTER

    if channel not in pset.channels:
        return []
    row = pset.channel_matrix[list(pset.channels).index(channel)]
    faps = {int(k) + 1 for k in np.nonzero(row)[0]}
    if pset.param("engine", "outer_lips", True):
        faps |= {o for i, o in INNER_OUTER if i in faps and not pset.channel_matrix[:, o - 1].any()}
    return sorted(faps)


def gap_response(model, faps: list[int], verts: dict[str, tuple[int, int]] | None = None,
                 levels=RESPONSE_LEVELS) -> tuple[list[float], list[float]]:
    """(values, gap closing in model units): how much the FAPs ``faps``, all at one value (FAP units), close
    the inner-lip gap: :func:`mesh_lip_gap` at 0 minus at the value, i.e. the lower lip's rise (FP 2.3) minus
    the upper lip's (FP 2.2); made monotone (running maximum).  A lip that pushes the other lip ahead beyond
    contact (the default model's ``press_from``) closes no more there: a plateau — and where the pushes of
    several FAPs of one lip add up, the gap would even open again, which the running maximum keeps flat (use
    :func:`plateau_start` to stay below it)."""
    from ..animate import decode

    verts = lip_vertices(model) if verts is None else verts
    lv = [float(x) for x in levels]
    st = FapStream.empty(len(lv), 25.0)
    for f in faps:
        st.set_fap(f, np.array(lv, np.float32))
    gap = mesh_lip_gap(decode(model, st, exact=False), verts)
    closing = np.maximum.accumulate(gap[0] - gap)
    return lv, [float(x) for x in closing]


def closure_calibration(model, probe: float = 200.0, press: float | None = None,
                        lang: str | PhonemeSet = "en", lip_probe: float = 20.0) -> dict[str, Any]:
    """What :func:`~mpeg4fa.speech.lipsync` needs to close ``model``'s lips on the mesh, all measured on the
    inner-lip gap (:func:`mesh_lip_gap`, vertices of :func:`lip_vertices` at ``lip_probe``).

    ``fap5_response``: (FAP 5 values, decrease of the gap in model units, monotone) — how much FAP 5 closes
    the gap, sent the way lipsync sends it (with the other FAPs of the phoneme set's ``llip`` channel at the
    same value: 10, 11, 52, 57, 58; :func:`channel_faps`, :func:`gap_response`): the lower lip's rise minus
    the upper lip's, so a lower lip that pushes the upper lip ahead beyond contact gives a plateau there and
    ``lipsync`` asks FAP 5 only for what it really closes (the upper lip, ``fap4_response``, closes the rest
    of a closure; what expressions open beyond that is removed by dipping them inside closures);
    ``fap4_response``: the same for FAP 4 and the ``ulip`` channel (the upper lip lowered); ``fap5_per_unit``:
    the initial slope of ``fap5_response``, gap closing per FAP 5 unit at ``lip_probe`` (free lip motion);
    ``jaw_gain``: how far FAP 3 opens the gap (at ``probe``), in those FAP 5 units per FAP 3 unit (0 when the
    jaw table leaves the lip contour alone, as the MPEG-4 text says; 1 when the lip rides on the jaw);
    ``press``: FAP 5 units beyond that, the phoneme set's ``press`` plus the neutral inner-lip gap (a model
    whose neutral lips do not quite touch, MPEG4-FBA.md §4.3, needs that much more); ``neutral_gap``: that
    gap in model units; ``expression_gap``: {expression: (intensities, lip-gap change in model units)} for
    the expressions whose tables move the lips (``lipsync(..., calibration=...)`` cancels them inside
    closures)."""
    from ..animate import decode

    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    verts = lip_vertices(model, lip_probe)
    lower = channel_faps(pset, "llip") or [5]
    upper = channel_faps(pset, "ulip") or [4]
    neutral = decode(model, FapStream.empty(1, 25.0), exact=False)
    g0 = float(mesh_lip_gap(neutral, verts)[0])
    gj = mesh_lip_gap(_probe(model, {3: probe}), verts)
    g5 = mesh_lip_gap(_probe(model, {f: lip_probe for f in lower}), verts)
    up = float(g5[0] - g5[1]) / lip_probe
    down = float(gj[1] - gj[0]) / probe
    gain = down / up if up > 0 else 1.0
    base = float(press if press is not None else pset.param("bilabial", "press", 6.0))
    extra = max(g0, 0.0) / up if up > 0 else 0.0
    # how far each expression table opens the lips (model units) at intensities 0, 16, 32, 48, 63 (D5)
    levels = [0, 16, 32, 48, 63]
    expr_gap = {}
    for e in range(1, 7):
        if not model.has_table(2, e):
            continue
        st = FapStream.empty(len(levels), 25.0)
        st.expression[:, 0] = e
        st.expression[:, 1] = levels
        st.mask[:, 1] = True
        gaps = mesh_lip_gap(decode(model, st, exact=False), verts) - g0
        if np.abs(gaps).max() > 1e-9:
            expr_gap[e] = (levels, [float(x) for x in gaps])
    return {"jaw_gain": gain, "press": base + extra, "neutral_gap": g0, "fap5_per_unit": up,
            "expression_gap": expr_gap, "fap5_response": gap_response(model, lower, verts),
            "fap4_response": gap_response(model, upper, verts)}


def calibrate_jaw_gain(model, probe: float = 200.0) -> float:
    """How far FAP 3 opens the inner-lip gap of ``model`` (it carries the lower lip), in FAP 5 units per
    FAP 3 unit."""
    return closure_calibration(model, probe)["jaw_gain"]


def mesh_quality(model, stream: FapStream, timings: Timings, lang: str | PhonemeSet = "en",
                 closure_bound: float | None = None) -> dict[str, Any]:
    """Bilabial closure measured on the decoded mesh: share of /p b m/ whose inner-lip gap (FP 2.2 − 2.3,
    y) drops to ≤ closure_bound × MNS (model units) inside the phoneme."""
    from ..animate import decode

    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    cb = float(closure_bound if closure_bound is not None else pset.param("quality", "closure_bound", 20.0))
    mns = float(model.fapu["MNS0"]) / 1024.0
    verts = lip_vertices(model)
    anim = decode(model, stream, exact=False)
    gap = mesh_lip_gap(anim, verts)
    times = stream.times
    phs = resolve(timings, pset)
    res: dict[str, Any] = {"count": 0, "ok": 0, "failures": [], "bound_model_units": cb * mns}
    for i, ph in enumerate(phs):
        if ph.closure != "bilabial":
            continue
        fr = interval_frames(times, float(timings.start[i]), float(timings.end[i]))
        g = float(gap[fr].min())
        res["count"] += 1
        if g <= cb * mns:
            res["ok"] += 1
        else:
            res["failures"].append({"label": timings.labels[i], "start": float(timings.start[i]), "gap": g})
    res["share"] = res["ok"] / res["count"] if res["count"] else math.nan
    res["max_open_gap"] = float(gap.max())
    return res
