"""Measures of phoneme timings found in audio against timings where the truth is known (espeak-ng's own
phoneme events): boundary error and bilabial closure recall.

- :func:`boundary_errors`: both label sequences are resolved to phonemes (each through its own phoneme set
  and alphabet; pauses and diphthong splits left out), matched in order (:class:`difflib.SequenceMatcher`
  on the phoneme names: only identical phonemes in matching runs count), and for each matched phoneme the
  start-time difference is taken (s).  ``matched`` says how many phonemes the truth had and how many were
  paired.
- :func:`closure_recall`: the share of the truth's /p b m/ (closure class ``bilabial``) inside which —
  widened by ``tolerance`` on each side, 30 ms by default, because espeak-ng starts a stop's event at its
  burst with the closure's silence just before — the stream's FAP-level inner-lip gap (jaw_gain·FAP 3 −
  FAP 4 − FAP 5, :func:`~mpeg4fa.speech.coarticulation.mouth_opening`) reaches ≤ ``bound`` (20 MNS).
"""

from __future__ import annotations

import difflib
from typing import Any

import numpy as np

from ..fap.stream import FapStream
from ..speech.coarticulation import mouth_opening, resolve
from ..speech.phonemes import PhonemeSet, load_phoneme_set
from ..speech.timings import Timings
from .lipsync import filled_values


def _named(t: Timings, pset: PhonemeSet) -> list[tuple[str, float]]:
    out: list = []
    for ph, s in zip(resolve(t, pset), t.start):
        if not ph.is_pause:
            if out and out[-1][0] == ph.name and ph.name in ("ʔ",):
                continue
            out.append((ph.name, float(s)))
    return out


def boundary_errors(found: Timings, truth: Timings, found_set: PhonemeSet | str = "en",
                    truth_set: PhonemeSet | str | None = None) -> dict[str, Any]:
    """{errors: (K,) |start difference| s of the matched phonemes, median_ms, mean_ms, p90_ms, matched,
    truth_phonemes} (see the module docstring)."""
    fs = found_set if isinstance(found_set, PhonemeSet) else load_phoneme_set(found_set)
    ts = fs if truth_set is None else truth_set if isinstance(truth_set, PhonemeSet) else load_phoneme_set(truth_set)
    a, b = _named(found, fs), _named(truth, ts)
    sm = difflib.SequenceMatcher(a=[x[0] for x in a], b=[x[0] for x in b], autojunk=False)
    err = []
    for blk in sm.get_matching_blocks():
        for k in range(blk.size):
            err.append(abs(a[blk.a + k][1] - b[blk.b + k][1]))
    e = np.asarray(err, np.float64)

    def stat(f) -> float:
        return float(f(e)) * 1000 if e.size else float("nan")

    return {"errors": e, "median_ms": stat(np.median), "mean_ms": stat(np.mean),
            "p90_ms": stat(lambda x: np.percentile(x, 90)), "matched": int(e.size), "truth_phonemes": len(b)}


def closure_recall(stream: FapStream, truth: Timings, truth_set: PhonemeSet | str = "en", tolerance: float = 0.03,
                   bound: float = 20.0, jaw_gain: float = 0.0) -> dict[str, Any]:
    """{count, ok, recall, closed_share} for the truth's bilabials (module docstring); ``closed_share``:
    the share of all frames with the lips closed (pauses included: neutral lips touch)."""
    ps = truth_set if isinstance(truth_set, PhonemeSet) else load_phoneme_set(truth_set)
    gap = mouth_opening(filled_values(stream), jaw_gain)
    closed = gap <= bound
    t = stream.times
    n = ok = 0
    for ph, s, e in zip(resolve(truth, ps), truth.start, truth.end):
        if ph.closure != "bilabial":
            continue
        n += 1
        fr = (t >= s - tolerance) & (t <= e + tolerance)
        if not fr.any():
            fr = np.zeros(t.size, bool)
            fr[int(np.argmin(np.abs(t - (s + e) / 2)))] = True
        ok += bool(closed[fr].any())
    return {"count": n, "ok": ok, "recall": ok / n if n else float("nan"),
            "closed_share": float(closed.mean()) if closed.size else float("nan")}
