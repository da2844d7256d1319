"""The FAP contact sheet: every FAP 3..68 at its negative and positive extreme beside the neutral face
(optionally visemes 1..14 and expressions 1..6), each block labelled with the FAP number and name.

Extremes (document-worthy choice): for FAP f with documented range R_f = [−B·QP, B·QP] (D10,
``spec.fap(f).documented_range``; [0, B·QP] for unidirectional FAPs) the sheet shows
``±min(fraction × B·QP, cap[units])`` with ``fraction = 0.5`` and the caps of :data:`CAPS`: half an MNS0
for jaw and vertical lip motion, a quarter of MW0/ENS0/ES0 for corner, brow, cheek and nose motion, none
for eyelids and pupils (half their range: a half-closed lid), 0.4 rad for angles.  The documented ranges are
generous (open_jaw allows 4.2 × MNS0, head_pitch ±3.16 rad); half of them would tear a face apart.  The caps
are near the largest values of the published Xface/VREng streams (../shared/realdata: open_jaw 573,
raise_l_i_eyebrow 255, stretch_l_cornerlip 110, head_yaw 56298).  Unidirectional FAPs show only the positive extreme.
Visemes and expressions are shown at full amplitude (blend / intensity 63, D5).  The tongue FAPs (group 6)
are shown with the mouth open (:data:`CONTEXT`: jaw 400, lips parted) in all three cells, neutral included,
since a closed mouth hides the tongue.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import spec
from ..animate.animation import Animation
from .camera import frame_camera

#: cap of the shown extreme per FAP unit, in FAP units (FAPU counts, or AU = 1e-5 rad).
CAPS: dict[str, float] = {"IRISD": 1080.0, "MNS": 512.0, "MW": 256.0, "ENS": 256.0, "ES": 256.0, "AU": 40000.0}
FRACTION = 0.5
#: FAP group -> low-level values added to the three cells of its FAPs (and to their own neutral cell): the
#: tongue (6) is shown in an open mouth (jaw 400 MNS, lower lip following it, upper lip raised a little)
CONTEXT: dict[int, dict[int, float]] = {6: {3: 400.0, 4: -120.0, 51: -120.0, 5: -330.0, 52: -330.0,
                                            10: -280.0, 11: -280.0, 57: -280.0, 58: -280.0}}

#: crop key -> feature-point groups framing the cells (None = every feature point: the whole head).  Keys
#: are FAP groups (faps.csv: 2 jaw/lips, 3 eyes, 4 brows, 5 cheeks, 6 tongue, 7 head, 8 outer lips, 9 nose,
#: 10 ears); visemes use the mouth crop (1), expressions the face without skull and ears (0).
_FACE = (2, 3, 4, 5, 8, 9)
REGIONS: dict[int, tuple[int, ...] | None] = {0: _FACE, 1: (2, 8, 9), 2: (2, 8, 9), 3: (3, 4), 4: (3, 4),
                                              5: _FACE, 6: (2, 8, 9), 7: None, 8: (2, 8, 9), 9: (9, 3),
                                              10: (10, 3, 9)}


@dataclass(frozen=True)
class SheetEntry:
    """One block of the sheet: ``kind`` "fap", "viseme" or "expression"; ``number``; ``label``; the values
    shown (``values``: negative-or-None, positive) in FAP units; ``group`` for the crop; ``context``: other
    FAP values shown in all three cells ((fap_id, value) pairs, :data:`CONTEXT`)."""

    kind: str
    number: int
    label: str
    values: tuple[float | None, float]
    group: int
    context: tuple[tuple[int, float], ...] = ()


def sheet_extremes(fap_id: int, fraction: float = FRACTION) -> tuple[float | None, float]:
    """(negative or None for unidirectional FAPs, positive) values shown for FAP ``fap_id`` (3..68)."""
    f = spec.fap(fap_id)
    lo, hi = f.documented_range
    v = float(min(fraction * hi, CAPS.get(f.units, fraction * hi)))
    v = float(np.round(v))
    return (None if f.unidirectional or lo >= 0 else -v, v)


def sheet_entries(high_level: bool = False, fraction: float = FRACTION,
                  faps: list[int] | None = None) -> list[SheetEntry]:
    """The blocks of a contact sheet, in order (FAPs, then visemes 1..14 and expressions 1..6)."""
    out = []
    for n in faps or range(3, 69):
        f = spec.fap(n)
        ctx = tuple(sorted((k, v) for k, v in CONTEXT.get(f.group, {}).items() if k != n))
        out.append(SheetEntry("fap", n, f"{n} {f.name}", sheet_extremes(n, fraction), f.group, ctx))
    if high_level:
        for v in range(1, spec.N_VISEMES):
            vis = spec.viseme(v)
            out.append(SheetEntry("viseme", v, f"viseme {v} {vis.label or ' '.join(vis.phonemes)}",
                                  (None, 63.0), 1))
        for e in range(1, spec.N_EXPRESSIONS):
            out.append(SheetEntry("expression", e, f"expression {e} {spec.expression(e).name}", (None, 63.0), 0))
    return out


def sheet_stream(entries: list[SheetEntry], fps: float = 25.0):
    """A FapStream: frame 0 neutral, then per entry its negative (if any) and positive extreme (entries with a
    ``context``: first their own neutral frame, the context alone; the context is in all their frames).  Every
    FAP is transmitted in every frame (zeros elsewhere) so the "hold" policy (D6) carries nothing over.
    Returns (stream, per-entry (negative frame or None, positive frame, neutral frame))."""
    from ..fap.stream import FapStream

    n = 1 + sum(1 + (e.values[0] is not None) + bool(e.context) for e in entries)
    st = FapStream.empty(n, fps=fps, name="mpeg4fa contact sheet")
    st.mask[:, :] = True
    where: list[tuple[int | None, int, int]] = []
    k = 1
    for e in entries:
        neg_frame, neutral_frame = None, 0
        if e.context:
            neutral_frame = k
            k += 1
        for val in e.values:
            if val is None:
                continue
            if e.kind == "fap":
                st.values[k, e.number - 1] = val
            elif e.kind == "viseme":
                st.viseme[k] = (e.number, 0, int(val), 0)
            else:
                st.expression[k] = (e.number, int(val), 0, 0, 0, 0)
            if val < 0:
                neg_frame = k
            k += 1
        for f, v in e.context:                  # (an entry with a context has its own neutral frame)
            st.values[neutral_frame:k, f - 1] = v
        where.append((neg_frame, k - 1, neutral_frame))
    return st, where


def _has_table(model: Any, e: SheetEntry) -> bool | None:
    has = getattr(model, "has_table", None)
    if has is None:
        return None
    return bool(has(e.number, 0) if e.kind == "fap" else has(1 if e.kind == "viseme" else 2, e.number))


def _region_points(fp: np.ndarray | None, group: int) -> np.ndarray | None:
    groups = REGIONS.get(group)
    if fp is None or groups is None:
        return None
    rows = [p.fdp_index for p in spec.feature_points() if p.group in groups]
    pts = fp[rows]
    pts = pts[np.isfinite(pts).all(1)]
    return pts if len(pts) >= 3 else None


def compose_sheet(animation: Animation, entries: list[SheetEntry], where: list[tuple[int | None, int, int]],
                  path: str | os.PathLike, *, cell: int = 160, columns: int = 4, crop: bool = True,
                  view: str = "front", aa: bool | str = "ssaa", notes: list[str] | None = None,
                  title: str = "", progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """Render and tile a contact sheet from an animation whose frame 0 is neutral and whose frames
    ``where[i]`` = (negative or None, positive, own neutral or 0) are entry i's (:func:`sheet_stream`); writes a
    PNG at ``path`` and returns the (H, W, 3) image.

    crop: frame each FAP's block on the feature points of its region (mouth, eyes, nose; whole face for
    cheeks, ears, head rotation); otherwise every cell shows the whole face.  notes: per entry an extra
    label suffix (e.g. "no table").  progress: called as ``progress(done, total)`` after each entry.
    """
    from .gl import import_pil
    from .renderer import Renderer
    from .video import write_png

    Image, ImageDraw, _ = import_pil()
    from .renderer import _font

    fp = animation.feature_points
    label_h = max(14, cell // 8)
    font = _font(max(10, label_h - 4))
    block_w, block_h = 3 * cell, cell + label_h
    rows = (len(entries) + columns - 1) // columns
    title_h = label_h + 6 if title else 0
    canvas = np.full((title_h + rows * block_h, columns * block_w, 3), 255, np.uint8)
    blank = np.full((cell, cell, 3), 235, np.uint8)
    with Renderer(animation, size=cell, view=view, aa=aa) as r:
        whole = r.camera
        cams: dict[int, Any] = {}
        neutral: dict[int, np.ndarray] = {}
        for i, (e, (neg, pos, neutral_frame)) in enumerate(zip(entries, where)):
            if progress is not None:
                progress(i, len(entries))
            key = e.group if crop else -1
            if key not in cams:
                pts = _region_points(fp, e.group) if crop else None
                if pts is not None:
                    span = np.ptp(pts, axis=0).max()
                    pad = np.array([[0, -0.35 * span, 0], [0, 0.2 * span, 0]])
                    cams[key] = frame_camera(np.vstack([pts, pts.mean(0) + pad]), fp, view, margin=0.12)
                else:
                    cams[key] = whole
            r.set_camera(cams[key])
            if neutral_frame:
                neutral_cell = r.frame_index(neutral_frame)
            else:
                if key not in neutral:
                    neutral[key] = r.frame_index(0)
                neutral_cell = neutral[key]
            cells = [r.frame_index(neg) if neg is not None else blank, neutral_cell, r.frame_index(pos)]
            y0 = title_h + (i // columns) * block_h
            x0 = (i % columns) * block_w
            canvas[y0 + label_h:y0 + block_h, x0:x0 + block_w] = np.hstack(cells)
    img = Image.fromarray(canvas)
    draw = ImageDraw.Draw(img)
    if title:
        draw.text((6, 3), title, font=font, fill=(0, 0, 0))
    for i, e in enumerate(entries):
        y0 = title_h + (i // columns) * block_h
        x0 = (i % columns) * block_w
        low, high = e.values
        if e.kind == "fap":
            unit = spec.fap(e.number).units
            rng = f"±{high:g}" if low is not None else f"+{high:g}"
            text = f"{e.label}  {rng} {unit}"
        else:
            text = f"{e.label}  {high:g}"
        if e.context:
            text += "  (mouth open)" if e.group == 6 else "  (with context)"
        if notes and notes[i]:
            text += f"  ({notes[i]})"
        draw.text((x0 + 4, y0 + 2), text, font=font, fill=(160, 0, 0) if notes and notes[i] else (0, 0, 0))
        draw.line([(x0, y0), (x0, y0 + block_h)], fill=(180, 180, 180))
    out = np.asarray(img)
    write_png(out, path)
    return out


def contact_sheet(model: Any, path: str | os.PathLike, *, high_level: bool = False, cell: int = 160,
                  columns: int = 4, crop: bool = True, fraction: float = FRACTION, view: str = "front",
                  faps: list[int] | None = None, decode_options: dict | None = None,
                  progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Write the contact sheet of ``model`` (a FaceModel; None = the default model) to a PNG at ``path``.

    Decodes one stream holding every extreme (:func:`sheet_stream`) with :func:`mpeg4fa.decode`.  Returns
    ``{"entries": n, "size": (W, H), "missing_tables": [labels], "warnings": [...]}``.
    """
    import mpeg4fa

    if model is None:
        model = mpeg4fa.load_model(None)
    entries = sheet_entries(high_level, fraction, faps)
    st, where = sheet_stream(entries)
    anim = mpeg4fa.decode(model, st, **{"exact": False, **(decode_options or {})})
    notes = []
    for e in entries:
        has = _has_table(model, e)
        notes.append("no table" if has is False else "")
    name = getattr(model, "name", "")
    img = compose_sheet(anim, entries, where, path, cell=cell, columns=columns, crop=crop, view=view,
                        notes=notes, title=f"mpeg4fa contact sheet: {name}" if name else "mpeg4fa contact sheet",
                        progress=progress)
    return {"entries": len(entries), "size": (img.shape[1], img.shape[0]),
            "missing_tables": [e.label for e, n in zip(entries, notes) if n],
            "warnings": [str(w) for w in anim.warnings]}
