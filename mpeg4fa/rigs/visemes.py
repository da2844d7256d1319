"""Viseme files: Oculus per-frame viseme weights (JSON), viseme timelines (Azure viseme events, Amazon Polly
speech marks, Oculus), Rhubarb mouth cues (TSV, JSON) (issue 24).

Timelines become per-frame weights: each event is a key where its viseme has weight 1; between two events
the weights cross-fade linearly (the way avatar players blend visemes); the last event holds for one frame.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._io import atomic_open
from ..errors import ParseError
from . import _jsonpos
from .capture import Curves, _read_text, parse_weight_json
from .mapping import OCULUS_NAMES, Cues, Rig

ALIASES = {f"viseme_{n}": n for n in OCULUS_NAMES}


def _timeline(events: list[tuple[float, int]], fps: float, source: str) -> Curves:
    """Per-frame weights (T, 15) at ``fps`` from (time s, viseme index) events sorted by time."""
    if not events:
        return Curves(np.zeros(0), np.zeros((0, 15)), list(OCULUS_NAMES), np.ones(15, bool), source=source)
    times = np.array([e[0] for e in events])
    vis = np.array([e[1] for e in events])
    frames = np.arange(int(round(times[0] * fps)), int(round(times[-1] * fps)) + 2)
    ft = frames / fps
    w = np.zeros((len(frames), len(OCULUS_NAMES)))
    k = np.clip(np.searchsorted(times, ft, side="right") - 1, 0, len(times) - 1)
    nxt = np.minimum(k + 1, len(times) - 1)
    span = np.where(nxt > k, times[nxt] - times[k], 1.0)
    a = np.clip((ft - times[k]) / span, 0.0, 1.0)
    a = np.where(nxt > k, a, 0.0)
    rows = np.arange(len(frames))
    np.add.at(w, (rows, vis[k]), 1.0 - a)
    np.add.at(w, (rows, vis[nxt]), a)
    return Curves(ft, w, list(OCULUS_NAMES), np.ones(15, bool), source=source)


def read_azure(text: str, source: str, rig: Rig, fps: float) -> Curves:
    """Azure Speech viseme events: a JSON list (or ``{"visemes": [...]}`` / JSON lines) of
    ``{"VisemeId": n, "AudioOffset": ticks of 100 ns}`` (``visemeId``/``audioOffset`` and
    ``viseme_id``/``audio_offset`` also read); ids map through oculus.toml [azure]."""
    items, poss = _events(text, source, ("visemes", "events"))
    ev = []
    for it, (pos, path) in zip(items, poss):
        if not isinstance(it, dict):
            raise pos.error("an event must be an object", path)
        vid = next((it[k] for k in ("VisemeId", "visemeId", "viseme_id") if k in it), None)
        off = next((it[k] for k in ("AudioOffset", "audioOffset", "audio_offset") if k in it), None)
        if vid is None or off is None:
            raise pos.error("an Azure viseme event needs VisemeId and AudioOffset", path)
        if not isinstance(vid, int) or vid not in rig.azure:
            raise pos.error(f"unknown Azure viseme id {vid!r} (0..21)", path)
        if isinstance(off, bool) or not isinstance(off, (int, float)) or not np.isfinite(off) or off < 0:
            raise pos.error(f"AudioOffset must be a non-negative number of 100-ns ticks, not {off!r}", path)
        ev.append((float(off) * 1e-7, OCULUS_NAMES.index(rig.azure[vid]), pos, path))
    return _sorted(ev, fps, source)


def read_polly(text: str, source: str, rig: Rig, fps: float) -> Curves:
    """Amazon Polly speech marks (JSON lines or a list): ``{"time": ms, "type": "viseme", "value": "p"}``;
    other mark types are skipped; symbols map through oculus.toml [polly]."""
    items, poss = _events(text, source, ("marks",))
    ev = []
    for it, (pos, path) in zip(items, poss):
        if not isinstance(it, dict) or it.get("type") != "viseme":
            continue
        val, t = it.get("value"), it.get("time")
        if val not in rig.polly:
            raise pos.error(f"unknown Polly viseme {val!r} (one of {' '.join(rig.polly)})", path + ("value",))
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not np.isfinite(t) or t < 0:
            raise pos.error(f"time must be a non-negative number of milliseconds, not {t!r}", path + ("time",))
        ev.append((float(t) * 1e-3, OCULUS_NAMES.index(rig.polly[val]), pos, path))
    return _sorted(ev, fps, source)


def _events(text: str, source: str, keys: tuple[str, ...]) -> tuple[list, list]:
    stripped = text.lstrip()
    if stripped.startswith("{") and "\n{" in stripped.rstrip():
        vals, poss, _ = _jsonpos.loads_lines(text, source)
        return vals, [(p, ()) for p in poss]
    doc, pos = _jsonpos.loads(text, source)
    base: tuple = ()
    if isinstance(doc, dict):
        k = next((k for k in keys if k in doc), None)
        if k is None:
            return [doc], [(pos, ())]
        doc, base = doc[k], (k,)
    if not isinstance(doc, list):
        raise pos.error("expected a list of events", base)
    return doc, [(pos, base + (i,)) for i in range(len(doc))]


def _sorted(ev: list, fps: float, source: str) -> Curves:
    for a, b in zip(ev, ev[1:]):
        if b[0] < a[0]:
            raise b[2].error(f"event at {b[0]:.6g} s comes before the previous one ({a[0]:.6g} s)", b[3])
    return _timeline([(e[0], e[1]) for e in ev], fps, source)


def read_visemes(path: str | Path, rig: Rig, *, fps: float = 25.0, lenient: bool = False,
                 format: str = "auto") -> Curves:
    """A viseme file: ``oculus`` per-frame weights JSON (:func:`write_oculus_json`'s layout), ``azure``
    events, ``polly`` speech marks (``auto``: by content)."""
    text = _read_text(path)
    src = str(path)
    if format == "auto":
        if '"VisemeId"' in text or '"visemeId"' in text or '"viseme_id"' in text:
            format = "azure"
        elif '"type"' in text and '"viseme"' in text and '"value"' in text:
            format = "polly"
        else:
            format = "oculus"
    if format == "azure":
        return read_azure(text, src, rig, fps)
    if format == "polly":
        return read_polly(text, src, rig, fps)
    if format != "oculus":
        raise ParseError(f"unknown viseme format {format!r}", source=src)
    return parse_weight_json(text, src, OCULUS_NAMES, lenient=lenient, aliases=ALIASES)


def write_oculus_json(curves: Curves, path: str | Path, fps: float) -> None:
    """``{"format": "mpeg4fa.oculus", "fps", "names": ["sil", ..., "ou"], "morphTargets": ["viseme_sil",
    ...], "frames": [{"time", "weights": [15]}]}``: per frame the 15 viseme weights (they sum to 1)."""
    frames = [{"time": round(float(t), 6), "weights": [round(float(x), 6) for x in row]}
              for t, row in zip(curves.times, curves.weights)]
    doc = {"format": "mpeg4fa.oculus", "fps": fps, "names": list(OCULUS_NAMES),
           "morphTargets": [f"viseme_{n}" for n in OCULUS_NAMES], "frames": frames}
    with atomic_open(path) as f:
        f.write(json.dumps(doc, separators=(",", ":")) + "\n")


def cue_track(viseme_weights: np.ndarray, times: np.ndarray, cues: Cues, fps: float,
              threshold: float = 0.3) -> list[tuple[float, float, str]]:
    """Mouth cues (start s, end s, cue) from per-frame viseme weights (T, 15): each frame takes the cue whose
    visemes weigh most, X when the mouth is closer to rest than ``threshold`` (sil weight > 1 − threshold);
    equal neighbours merge; the last cue ends one frame after the last frame."""
    if len(times) == 0:
        return []
    cw = np.zeros((len(times), len(cues.names)))
    np.add.at(cw.T, cues.of_viseme, viseme_weights.T)
    x = cues.names.index("X")
    speech = cw.copy()
    speech[:, x] = -1.0
    pick = np.argmax(speech, axis=1)
    pick = np.where(viseme_weights[:, 0] > 1.0 - threshold, x, pick)
    out: list[tuple[float, float, str]] = []
    end = float(times[-1]) + 1.0 / fps
    start = 0
    for k in range(1, len(times) + 1):
        if k == len(times) or pick[k] != pick[start]:
            t1 = float(times[k]) if k < len(times) else end
            out.append((float(times[start]), t1, cues.names[int(pick[start])]))
            start = k
    if out and out[0][0] > 0:
        out.insert(0, (0.0, out[0][0], "X"))
    return out


def write_rhubarb(cue_list: list[tuple[float, float, str]], path: str | Path, fmt: str) -> None:
    """Rhubarb's TSV (``start<TAB>cue`` per cue, then the end time with X) or JSON
    (``{"metadata": {"duration"}, "mouthCues": [{"start", "end", "value"}]}``)."""
    with atomic_open(path) as f:
        if fmt == "json":
            dur = cue_list[-1][1] if cue_list else 0.0
            doc = {"metadata": {"soundFile": "", "duration": round(dur, 2)},
                   "mouthCues": [{"start": round(a, 2), "end": round(b, 2), "value": c} for a, b, c in cue_list]}
            f.write(json.dumps(doc, indent=2) + "\n")
        else:
            for a, _, c in cue_list:
                f.write(f"{a:.2f}\t{c}\n")
            if cue_list and cue_list[-1][2] != "X":
                f.write(f"{cue_list[-1][1]:.2f}\tX\n")


def read_rhubarb(path: str | Path, cues: Cues, *, fps: float = 25.0) -> Curves:
    """Rhubarb mouth cues: TSV (``time<TAB>cue`` lines) or JSON (``mouthCues: [{start, end, value}]``) ->
    per-frame viseme weights (each cue's viseme, cross-faded between cue starts)."""
    text = _read_text(path)
    src = str(path)
    ev: list[tuple[float, int]] = []
    if text.lstrip().startswith("{"):
        doc, pos = _jsonpos.loads(text, src)
        items = doc.get("mouthCues") if isinstance(doc, dict) else None
        if not isinstance(items, list):
            raise pos.error("expected {\"mouthCues\": [...]}")
        for i, it in enumerate(items):
            p = ("mouthCues", i)
            if not isinstance(it, dict) or it.get("value") not in cues.names:
                raise pos.error(f"a cue needs a value {'/'.join(cues.names)}", p)
            t = it.get("start")
            if isinstance(t, bool) or not isinstance(t, (int, float)) or not np.isfinite(t):
                raise pos.error("`start` must be a number of seconds", p)
            if ev and t < ev[-1][0]:
                raise pos.error(f"cue at {t} s comes before the previous one", p + ("start",))
            ev.append((float(t), int(cues.viseme[cues.names.index(it["value"])])))
    else:
        for k, ln in enumerate(text.splitlines()):
            if not ln.strip():
                continue
            parts = ln.split("\t") if "\t" in ln else ln.split()
            try:
                t = float(parts[0])
            except (ValueError, IndexError):
                raise ParseError(f"expected `time<TAB>cue`, got {ln!r}", source=src, line=k + 1, col=1,
                                 snippet=ln) from None
            c = parts[1].strip() if len(parts) > 1 else ""
            if c not in cues.names or not np.isfinite(t):
                raise ParseError(f"unknown cue {c!r} (one of {' '.join(cues.names)})", source=src, line=k + 1,
                                 col=len(parts[0]) + 2, snippet=ln)
            if ev and t < ev[-1][0]:
                raise ParseError(f"time {t} s comes before the previous cue ({ev[-1][0]} s)", source=src,
                                 line=k + 1, col=1, snippet=ln)
            ev.append((t, int(cues.viseme[cues.names.index(c)])))
    return _timeline(ev, fps, src)
