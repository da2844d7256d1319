"""Articulation measured on a decoded mesh, per phoneme: lip closure, rounding (protrusion), the
labiodental tuck and the jaw opening — the language matrix's measures (docs/languages.md).

All values are in MNS counts (model units × 1024 / MNS0, D1), measured against the neutral face:

- ``gap``: inner-lip gap, y of the upper inner-lip vertex at FP 2.2 minus the lower one at 2.3
  (:func:`~mpeg4fa.quality.lipsync.lip_vertices`), minimum inside the phoneme (closure: ≤ 20);
- ``protrusion``: forward (+z) displacement of the upper inner-lip vertex, maximum inside the phoneme;
- ``tuck``: how far the lower inner-lip vertex moved back (−z) relative to the upper one (the lower lip
  tucked under the upper teeth, behind the upper lip, whatever the rounding around), maximum inside;
- ``jaw``: downward displacement of the skin vertex nearest FP 2.1 (bottom of the chin), maximum inside.

"Inside" = the frames with start ≤ t ≤ end, or the frame nearest the centre (:func:`interval_frames`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..fap.stream import FapStream
from ..speech.coarticulation import resolve
from ..speech.ipa import parse_label, vowel_height
from ..speech.phonemes import Phoneme, PhonemeSet, load_phoneme_set
from ..speech.timings import Timings
from .lipsync import interval_frames, lip_vertices


def chin_vertex(model) -> tuple[int, int]:
    """(mesh index, vertex index) of the vertex nearest FP 2.1 over the model's meshes (neutral pose)."""
    from .. import spec

    labels = [f.label for f in spec.feature_points()]
    p = np.asarray(model.feature_points[labels.index("2.1")], np.float64)
    best = (math.inf, 0, 0)
    for mi, pts in enumerate(model.deform({})):
        d = np.linalg.norm(np.asarray(pts, np.float64) - p, axis=1)
        k = int(np.argmin(d))
        if d[k] < best[0]:
            best = (float(d[k]), mi, k)
    return best[1], best[2]


def phoneme_height(ph: Phoneme) -> float | None:
    """Vowel height 0 (close) .. 1 (open) from the phoneme's IPA description (its derived features, or
    its IPA name parsed with ``facedefs/ipa.toml``); None for consonants, diphthongs and unparsable names."""
    h = vowel_height(ph.features)
    if h is not None or not ph.is_vowel or ph.split:
        return h
    segs = parse_label(ph.name)
    if not segs or len(segs) != 1 or segs[0].kind != "vowel":
        return None
    return max(0.0, min(1.0, float(segs[0].features.get("height", 0.5))))


def mesh_articulation(model, stream: FapStream, timings: Timings, lang: str | PhonemeSet = "en",
                      alphabet: str | None = None) -> list[dict[str, Any]]:
    """One dict per phoneme of ``timings``: label, start, end (s), class, rounded, height (vowels, else
    None) and the measures of the module docstring (MNS counts) on ``model`` decoded from ``stream``."""
    from ..animate import decode

    pset = lang if isinstance(lang, PhonemeSet) else load_phoneme_set(lang)
    mns = float(model.fapu["MNS0"]) / 1024.0
    verts = lip_vertices(model)
    chin = chin_vertex(model)
    anim = decode(model, stream, exact=False)
    (um, ui), (lm, li) = verts["upper"], verts["lower"]
    neutral = model.deform({})
    up = anim.meshes[um].points[:, ui] - np.asarray(neutral[um][ui])
    lo = anim.meshes[lm].points[:, li] - np.asarray(neutral[lm][li])
    ch = anim.meshes[chin[0]].points[:, chin[1]] - np.asarray(neutral[chin[0]][chin[1]])
    gap0 = float(neutral[um][ui][1] - neutral[lm][li][1])
    gap = (gap0 + up[:, 1] - lo[:, 1]) / mns
    out = []
    for i, ph in enumerate(resolve(timings, pset, alphabet)):
        fr = interval_frames(stream.times, float(timings.start[i]), float(timings.end[i]))
        if fr.size == 0 or ph.is_pause:
            continue
        out.append({"label": timings.labels[i], "start": float(timings.start[i]), "end": float(timings.end[i]),
                    "class": ph.cls, "rounded": bool(ph.rounded), "height": phoneme_height(ph),
                    "gap": float(gap[fr].min()), "protrusion": float(up[fr, 2].max() / mns),
                    "tuck": float((up[fr, 2] - lo[fr, 2]).max() / mns), "jaw": float(-ch[fr, 1].min() / mns)})
    return out


def articulation_summary(rows: list[dict[str, Any]], closure_bound: float = 20.0, protrusion_bound: float = 60.0,
                         tuck_bound: float = 40.0, open_from: float = 0.75, close_to: float = 0.2) -> dict[str, Any]:
    """The language matrix's figures from :func:`mesh_articulation` rows: bilabial closures (gap ≤
    ``closure_bound``), rounded vowels protruding (≥ ``protrusion_bound``), labiodentals tucking the lower
    lip (≥ ``tuck_bound``), and the mean jaw drop of open (height ≥ ``open_from``) and close (≤
    ``close_to``) vowels.  Counts as {count, ok}; means in MNS counts (NaN when there are none)."""
    def share(sel, ok):
        r = [x for x in rows if sel(x)]
        return {"count": len(r), "ok": sum(bool(ok(x)) for x in r)}

    bil = share(lambda x: x["class"] == "bilabial", lambda x: x["gap"] <= closure_bound)
    rnd = share(lambda x: x["class"] == "vowel" and x["rounded"], lambda x: x["protrusion"] >= protrusion_bound)
    lab = share(lambda x: x["class"] == "labiodental", lambda x: x["tuck"] >= tuck_bound)
    opn = [x["jaw"] for x in rows if x["height"] is not None and x["height"] >= open_from]
    cls = [x["jaw"] for x in rows if x["height"] is not None and x["height"] <= close_to]
    return {"bilabial": bil, "rounded": rnd, "labiodental": lab,
            "jaw_open": float(np.mean(opn)) if opn else math.nan, "jaw_close": float(np.mean(cls)) if cls else math.nan,
            "open_vowels": len(opn), "close_vowels": len(cls)}
