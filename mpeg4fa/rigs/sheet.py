"""A picture of every shape of a rig on a face model (docs/img/arkit_shapes.png): one cell per shape at weight
1.0, decoded from its FAP combination with the model's FaceDefTables, framed on the region it moves.

    python -c "from mpeg4fa.rigs.sheet import rig_sheet; rig_sheet(None, 'docs/img/arkit_shapes.png')"
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .mapping import Rig, load_rig

#: shape name prefix -> feature-point groups of the crop (as mpeg4fa.render.sheet.REGIONS)
_CROPS = (("eye", (3, 4)), ("brow", (3, 4)), ("cheekSquint", (3, 5, 2, 8)), ("cheekPuff", (2, 3, 5, 8, 9)),
          ("nose", (2, 3, 8, 9)), ("jaw", (2, 8, 9)), ("mouth", (2, 8, 9)), ("tongue", (2, 8, 9)))
#: shapes shown with another shape under them (a tongue comes out of an open mouth; ARKit defines
#: mouthClose as lips closed while the jaw is open)
CONTEXT = {"tongueOut": ("jawOpen", 0.8), "mouthClose": ("jawOpen", 1.0)}


def _crop(name: str) -> tuple[int, ...]:
    return next(g for p, g in _CROPS if name.startswith(p))


def rig_sheet(model: Any, path: str | os.PathLike, *, rig: Rig | None = None, cell: int = 180,
              columns: int = 8) -> np.ndarray:
    """Render each shape of ``rig`` (default ARKit) at weight 1 on ``model`` (None = the default model) beside
    nothing else: a grid of labelled cells, neutral face first.  Writes a PNG; returns the (H, W, 3) image."""
    import mpeg4fa
    from .. import spec
    from ..fap.stream import FapStream
    from ..render.camera import frame_camera
    from ..render.gl import import_pil
    from ..render.renderer import Renderer, _font
    from ..render.video import write_png

    model = mpeg4fa.load_model(None) if model is None else model
    rig = rig or load_rig("arkit")
    n = len(rig.shapes)
    st = FapStream.empty(n + 1, fps=25.0)
    st.mask[:, 2:] = True
    labels = ["neutral"]
    for s, name in enumerate(rig.shapes):
        row = rig.matrix[s].copy()
        label = name
        if name in CONTEXT:
            other, w = CONTEXT[name]
            row += w * rig.matrix[rig.index(other)]
            label += f" +{other} {w:g}"
        st.values[s + 1] = row
        labels.append(label)
    anim = mpeg4fa.decode(model, st, exact=False)
    fp = anim.feature_points
    Image, ImageDraw, _ = import_pil()
    label_h = max(14, cell // 9)
    font = _font(max(9, label_h - 7))
    rows = (n + 1 + columns - 1) // columns
    canvas = np.full((rows * (cell + label_h), columns * cell, 3), 255, np.uint8)
    cams: dict[tuple | None, Any] = {}
    with Renderer(anim, size=cell, view="front", aa="ssaa") as r:
        whole = r.camera
        for k in range(n + 1):
            groups = _crop(rig.shapes[k - 1]) if k else None
            if groups not in cams:
                if groups is None or fp is None:
                    cams[groups] = whole
                else:
                    idx = [p.fdp_index for p in spec.feature_points() if p.group in groups]
                    pts = fp[idx]
                    pts = pts[np.isfinite(pts).all(1)]
                    span = np.ptp(pts, axis=0).max()
                    pad = np.array([[0, -0.3 * span, 0], [0, 0.2 * span, 0]])
                    cams[groups] = frame_camera(np.vstack([pts, pts.mean(0) + pad]), fp, "front", margin=0.15)
            r.set_camera(cams[groups])
            y0, x0 = (k // columns) * (cell + label_h), (k % columns) * cell
            canvas[y0 + label_h:y0 + label_h + cell, x0:x0 + cell] = r.frame_index(k)
    img = Image.fromarray(canvas)
    draw = ImageDraw.Draw(img)
    for k, text in enumerate(labels):
        y0, x0 = (k // columns) * (cell + label_h), (k % columns) * cell
        draw.text((x0 + 3, y0 + 1), text, font=font, fill=(0, 0, 0))
        draw.line([(x0, y0), (x0, y0 + cell + label_h)], fill=(190, 190, 190))
    out = np.asarray(img)
    write_png(out, path)
    return out
