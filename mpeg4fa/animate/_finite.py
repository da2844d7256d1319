"""Quiet decoding (issue #29): float32 range checks that turn overflow into a positioned ValidationError
(D10: no non-finite number) instead of a numpy RuntimeWarning."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ValidationError
from ..model import tables as _tab
from ..model.facemodel import FaceModel
from .animation import Animation


def deltas32(model: FaceModel, ct: _tab.CoordTargets, scale: np.ndarray) -> list[np.ndarray]:
    """Per target, the deltas D × s_f as float32 (K, 3); a product beyond the float32 range is a positioned
    ValidationError (D10: no non-finite number; the library stays quiet: no overflow warning, issue #29)."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = [(ct.disp[j] * scale[j]).astype(np.float32) for j in range(len(ct))]
        finite = np.isfinite(np.concatenate([d.ravel() for d in out]).sum(dtype=np.float64)) if out else True
    if finite:
        return out
    j = next(j for j, d in enumerate(out) if not np.isfinite(d).all())
    node = model.tables[int(ct.table[j])].node
    pos = node.where("faceDefMesh")
    raise ValidationError(f"{ct.names[j]}: displacements × the FAP unit ({scale[j]:g}) are beyond the float32 "
                          f"range of the decoded points (D10)", pos.source if pos else model.source,
                          pos.line if pos else None, pos.col if pos else None)


def check_finite(anim: Animation, source: str, record_lines: np.ndarray | None, known: Any = ()) -> None:
    """Raise ValidationError at the first frame whose points or transform fields are not finite (``known``:
    indices of meshes already known finite: the compiled kernel checks what it writes)."""
    bad_frame, what = None, ""
    for k, m in enumerate(anim.meshes):
        if k in known:
            continue
        if not np.isfinite(m.points.sum(dtype=np.float64)):        # one pass, no temporary
            rows = np.flatnonzero(~np.isfinite(m.points.reshape(m.points.shape[0], -1)).all(axis=1))
            if rows.size and (bad_frame is None or rows[0] < bad_frame):
                bad_frame, what = int(rows[0]), f"the points of mesh {m.name}"
    for tr in anim.transforms:
        for name in ("translation", "rotation", "scale"):
            v = np.asarray(getattr(tr, name))
            if v.ndim and not np.isfinite(v).all():
                rows = (np.flatnonzero(~np.isfinite(v.reshape(v.shape[0], -1)).all(axis=1)) if v.ndim > 1
                        else np.zeros(1, np.int64))
                if len(rows) and (bad_frame is None or rows[0] < bad_frame):
                    bad_frame, what = int(rows[0]), f"the {name} of Transform {tr.name}"
    if bad_frame is None:
        return
    frame = int(anim.frame_numbers[bad_frame]) if anim.frame_numbers.size > bad_frame else bad_frame
    rec = int(record_lines[bad_frame]) if record_lines is not None and len(record_lines) > bad_frame else 0
    line = rec or None                                    # 0: a stream made in code
    raise ValidationError(f"frame {frame}: {what} leave the float32 range (the FAP values are too large for "
                          f"this model's tables; D10: no non-finite number)", source, line,
                          1 if line is not None else None)
