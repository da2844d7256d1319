"""Per-frame FAP values before any geometry: D6 fill policy, D7 mirroring, D5 amplitudes, D17 (the D10 checks
are ``mpeg4fa.fap.check_values``).

All functions are vectorised over frames: T frames, 68 FAP columns (column i = FAP i+1).
"""

from __future__ import annotations

import numpy as np

from .. import options as _options, spec
from ..errors import ValidationError
from ..fap.stream import FapStream
from ..model import tables as _tab

UNMASKED = _options.choices("unmasked")          # D6 (the table: mpeg4fa.options)
RANGE_CHECK = _options.choices("range_check")    # D10


def fill(mask: np.ndarray, values: np.ndarray, frame_numbers: np.ndarray, policy: str) -> np.ndarray:
    """D6: values (T, C) of untransmitted entries filled by ``policy`` ("hold" | "zero" | "interpolate").

    mask (T, C) bool; values (T, C); frame_numbers (T,) int64.  Returns (T, C) float64.
    """
    _options.check("unmasked", policy)
    mask = np.asarray(mask, bool)
    v = np.where(mask, np.asarray(values, np.float64), 0.0)
    t, c = v.shape
    if policy == "zero" or t == 0:
        return v
    gaps = ~mask.all(axis=0)                       # columns transmitted in every frame need no filling
    if not gaps.all():
        if gaps.any():
            v[:, gaps] = fill(mask[:, gaps], v[:, gaps], frame_numbers, policy)
        return v
    rows = np.arange(t)[:, None]
    cols = np.arange(c)[None, :]
    prev = np.maximum.accumulate(np.where(mask, rows, -1), axis=0)
    held = np.where(prev >= 0, v[np.maximum(prev, 0), cols], 0.0)
    if policy == "hold":
        return held
    nxt = np.minimum.accumulate(np.where(mask, rows, t)[::-1], axis=0)[::-1]
    has_p, has_n = prev >= 0, nxt < t
    vn = v[np.minimum(nxt, t - 1), cols]
    fn = np.asarray(frame_numbers, np.float64)
    n0 = fn[np.maximum(prev, 0)]
    n1 = fn[np.minimum(nxt, t - 1)]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(n1 > n0, (fn[:, None] - n0) / np.where(n1 > n0, n1 - n0, 1.0), 0.0)
    out = np.where(has_p & has_n, held + (vn - held) * frac, np.where(has_p, held, np.where(has_n, vn, 0.0)))
    return out


def fill_categorical(mask: np.ndarray, values: np.ndarray, policy: str) -> np.ndarray:
    """D6 for FAP 1/2 (categorical): "interpolate" acts as "hold".  mask (T,), values (T, k) → (T, k) int64."""
    pol = "hold" if policy == "interpolate" else policy
    m = np.repeat(np.asarray(mask, bool)[:, None], values.shape[1], axis=1)
    return fill(m, values, np.arange(values.shape[0]), pol).astype(np.int64)


def mirror(values: np.ndarray, transmitted: np.ndarray, mode: bool | str) -> np.ndarray:
    """D7: fill never-transmitted FAPs from their left/right and inner/outer counterparts.

    values (T, 68) after D6; transmitted (68,) bool: whether each FAP is transmitted anywhere in the input.
    mode: False | True | "lr" | "io".  Returns a new (T, 68) array.
    """
    _options.check("mirror", mode)
    out = np.array(values, dtype=np.float64, copy=True)
    if mode is False:
        return out
    avail = np.array(transmitted, bool, copy=True)
    if mode in (True, "lr"):
        new = avail.copy()
        for a, b in spec.LR_PAIRS:
            ia, ib = a - 1, b - 1
            if transmitted[ia] and not transmitted[ib]:
                out[:, ib] = out[:, ia]
                new[ib] = True
            elif transmitted[ib] and not transmitted[ia]:
                out[:, ia] = out[:, ib]
                new[ia] = True
        avail = new
    if mode in (True, "io"):
        for a, b in spec.IO_PAIRS:
            ia, ib = a - 1, b - 1
            if avail[ia] and not avail[ib]:
                out[:, ib] = out[:, ia]
            elif avail[ib] and not avail[ia]:
                out[:, ia] = out[:, ib]
    return out


def amplitudes(low: np.ndarray, vis: np.ndarray, expr: np.ndarray, highlevel_amplitude: str = "raw"
               ) -> np.ndarray:
    """Channel amplitudes A (T, N_CHANNELS + 1) float64 (last column 0: "no channel").

    low (T, 68) low-level values (columns 0/1 ignored); vis (T, 4) v1, v2, b, def; expr (T, 6) e1, i1, e2, i2,
    init, def (D5).  ``highlevel_amplitude="unit"`` divides the FAP 1/2 amplitudes by 63.
    """
    _options.check("highlevel_amplitude", highlevel_amplitude)
    t = low.shape[0]
    a = np.zeros((t, _tab.N_CHANNELS + 1))
    a[:, :68] = low
    a[:, 0:2] = 0.0
    scale = 1.0 / 63.0 if highlevel_amplitude == "unit" else 1.0
    v1, v2, b = vis[:, 0], vis[:, 1], vis[:, 2].astype(np.float64)
    for v in np.intersect1d(np.union1d(v1, v2), np.arange(1, 15)).tolist():    # the visemes that occur
        a[:, _tab.viseme_channel(v, 0)] = np.where(v1 == v, b, 0.0) * scale
        a[:, _tab.viseme_channel(v, 1)] = np.where(v2 == v, 63.0 - b, 0.0) * scale
    e1, i1, e2, i2 = expr[:, 0], expr[:, 1].astype(np.float64), expr[:, 2], expr[:, 3].astype(np.float64)
    for e in np.intersect1d(np.union1d(e1, e2), np.arange(1, 7)).tolist():     # the expressions that occur
        a[:, _tab.expression_channel(e, 0)] = np.where(e1 == e, i1, 0.0) * scale
        a[:, _tab.expression_channel(e, 1)] = np.where(e2 == e, i2, 0.0) * scale
    return a


_ALIASES = {"raise_b_lip_lm": 10, "raise_b_lip_rm": 11, "stretch_l_cornerlip_o": 53,
            "stretch_r_cornerlip_o": 54, "raise_l_cornerlib_o": 59}
_NOT_SET = 2**31 - 1


def scene_fap_stream(fap_node, source: str, strict_bifs: bool = False) -> FapStream:
    """D17: a scene's FAP node as a one-frame stream (frame 0, time 0); fields left at +I are not sent."""
    by_bifs = {f.bifs_name: f.id for f in spec.faps()}
    st = FapStream.empty(1, 25.0, source=source)
    for name, value in fap_node.fields.items():
        pos = fap_node.where(name)
        where = (pos.source, pos.line, pos.col) if pos else (source, None, None)
        if name == "viseme":
            if value is not None:
                st.mask[0, 0] = True
                st.viseme[0] = [int(value.fields.get(k, 0)) for k in
                                ("viseme_select1", "viseme_select2", "viseme_blend")] + [
                    int(bool(value.fields.get("viseme_def", False)))]
            continue
        if name == "expression":
            if value is not None:
                st.mask[0, 1] = True
                st.expression[0] = [int(value.fields.get(k, 0)) for k in
                                    ("expression_select1", "expression_intensity1", "expression_select2",
                                     "expression_intensity2")] + [
                    int(bool(value.fields.get("init_face", False))), int(bool(value.fields.get("expression_def",
                                                                                                False)))]
            continue
        if name in by_bifs:
            f = by_bifs[name]
        elif name in _ALIASES:
            f = _ALIASES[name]
            if strict_bifs:
                raise ValidationError(f"unknown FAP field {name!r} (BIFS name: {spec.fap(f).bifs_name}) "
                                      "(strict_bifs; D17)", *where)
        else:
            raise ValidationError(f"unknown FAP field {name!r} (D17)", *where)
        v = float(value)
        if not np.isfinite(v):
            if v == float("inf"):
                continue
            raise ValidationError(f"FAP {f} ({spec.FAP_NAMES[f]}) value '{value}' is not a finite number (D10)",
                                  *where)
        if int(v) == _NOT_SET:
            continue
        st.set_fap(f, v, 0)
    return st
