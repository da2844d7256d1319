"""A :class:`~mpeg4fa.model.facemodel.FaceModel` is immutable once ``from_scene`` returns it (issue 17): its
arrays are read-only, its lists of parts are tuples, its mappings are read-only views, and setting an attribute
raises :class:`dataclasses.FrozenInstanceError`.  So whatever the decoder derives from a model (its plans, cached
by :mod:`mpeg4fa.animate.plan` per model) cannot go stale.  A changed face is a new model: edit the scene and
build again."""

from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Any

import numpy as np

#: the attribute that marks a built model (checked by FaceModel.__setattr__)
FLAG = "_frozen_"


def readonly(a: Any) -> Any:
    """``a`` with writing switched off when it is an ndarray (other values unchanged)."""
    if isinstance(a, np.ndarray):
        a.flags.writeable = False
    return a


def freeze(model: Any) -> None:
    """Make ``model`` (a FaceModel whose building has finished) immutable, in place."""
    for c in model.coords:
        readonly(c.neutral)
    for m in model.meshes:
        for name in ("faces", "color", "vertex_colors", "texcoords", "neutral"):
            readonly(getattr(m, name))
    for t in model.transforms:
        for name in ("translation", "rotation", "scale", "center", "scale_orientation"):
            readonly(getattr(t, name))
    for op in model.ops:
        readonly(op.axis)
        readonly(op.vec)
    readonly(model.feature_points)
    readonly(model.fp_present)
    set_ = object.__setattr__
    for name in ("meshes", "coords", "transforms", "tables", "targets", "ops", "warnings", "skipped"):
        set_(model, name, tuple(getattr(model, name)))
    for name in ("fapu", "fapu_errors", "options"):
        set_(model, name, MappingProxyType(dict(getattr(model, name))))
    set_(model, FLAG, True)


def refuse(model: Any, name: str) -> None:
    """Raise for setting ``name`` on a built model."""
    raise dataclasses.FrozenInstanceError(
        f"cannot assign to field {name!r}: a FaceModel is immutable once built (build a new one from the scene)")
