"""Motion primitives of the authoring effects: rotations and the lead point's path G(a) of a recipe.

``rotation_matrix`` / ``rotate_many`` (Rodrigues), ``direction`` (a recipe's unit direction, model axes:
+x the face's left, +y up, +z forward) and ``path`` (the lead displacement in model units at amplitude a,
optionally non-linear with ``segments``: the interval borders of D2/D3 go at the segment ends).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import spec
from ..errors import ValidationError


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float)
    axis = axis / np.linalg.norm(axis)
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def _rot_many(P: np.ndarray, centre: np.ndarray, axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotate each point about ``centre``/``axis`` by its own angle (Rodrigues), (K, 3)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    v = P - centre
    c = np.cos(angles)[:, None]
    s = np.sin(angles)[:, None]
    return centre + v * c + np.cross(k, v) * s + k * (v @ k)[:, None] * (1 - c)


def _direction(recipe: dict[str, Any], fap: int) -> np.ndarray:
    d = recipe.get("direction")
    if d is None or isinstance(d, str):
        vec = spec.fap(fap).direction if d is None else {
            "up": (0, 1, 0), "down": (0, -1, 0), "left": (1, 0, 0), "right": (-1, 0, 0), "forward": (0, 0, 1),
            "back": (0, 0, -1)}.get(d)
        if vec is None:
            raise ValidationError(f"FAP {fap}: recipe needs a direction vector")
        return np.asarray(vec, float)
    v = np.asarray(d, float)
    if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) == 0:
        raise ValidationError(f"FAP {fap}: direction must be a non-zero [x, y, z]")
    return v / np.linalg.norm(v)


def _path(recipe: dict[str, Any], fap: int, fapu_f: float) -> Callable[[float], np.ndarray]:
    """G(a): the lead point's displacement (model units) at amplitude a, from ``direction`` and the optional
    non-linear ``segments`` (each: ``to`` = FAP value where it ends, ``direction``, ``scale``).  Segments with a
    positive ``to`` shape positive values, those with a negative ``to`` negative values (their ``direction``,
    like the recipe's, is that of positive motion: a negative value moves against it)."""
    d0 = _direction(recipe, fap) * float(recipe.get("amplitude", 1.0))
    segs = recipe.get("segments", [])
    if not segs:
        return lambda a: d0 * a

    def pieces_of(sel: list) -> list[tuple[float, float, np.ndarray]]:
        out, start = [], 0.0          # (start |a|, end |a|, slope vector) per segment, by increasing |a|
        for seg in sorted(sel, key=lambda s: abs(float(s["to"]))):
            end = abs(float(seg["to"])) * fapu_f
            dv = _direction({"direction": seg.get("direction", recipe.get("direction"))}, fap)
            out.append((start, end, dv * float(seg.get("scale", 1.0)) * float(recipe.get("amplitude", 1.0))))
            start = end
        return out

    pos = pieces_of([s for s in segs if float(s["to"]) > 0])
    neg = pieces_of([s for s in segs if float(s["to"]) < 0])

    def g(a: float) -> np.ndarray:
        pieces = pos if a > 0 else neg
        if a == 0 or not pieces:
            return d0 * a
        sgn, m = float(np.sign(a)), abs(a)
        out = np.zeros(3)
        for lo, hi, sl in pieces:
            if m > lo:
                out += sl * (min(m, hi) - lo)
        if m > pieces[-1][1]:
            out += pieces[-1][2] * (m - pieces[-1][1])
        return sgn * out

    return g
