"""``eyeball_thrust`` (FAPs 27/28): the eyeball moves in depth as a mesh table, the lids follow."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import weights as W
from ..builder import Effect, EffectBuilder, MeshMotion
from ..paths import _path
from ._eye import eye_mesh_fallback, eye_side


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    """The eyeball (sclera, iris, pupil) moves in depth as a mesh table, so its trajectory may saturate
    (``segments``; a FaceDefTransform translation is linear in the FAP, D4), and the lids and the skin
    round the eye opening follow it (``lid_follow``, default 1: the lids stay draped over the eyeball),
    fading out over ``follow_falloff`` (default 1.2 IRISD0) beyond ``follow_core`` (default 0.6 IRISD0)
    from the pupil.  The eye socket's wall (skin within ``socket_core``, default 0.15 IRISD0, of the eyeball's
    sphere, fading out over ``socket_falloff``, default 0.3 IRISD0) moves with the eyeball, so a sunk eyeball
    does not pass through it; the whole follow weight is then widened into its fold-free envelope at the
    check amplitudes (issue #19: FAPU-faithful thrust to +-200 ES without a fold round the eye)."""
    fap = r["fap"]
    side = eye_side(r)
    groups = ("eye_l", "pupil_l") if side > 0 else ("eye_r", "pupil_r")
    axis = np.array([0.0, 0.0, 1.0])
    parts = [p for p in eb.rig.parts if p.group in groups]
    if not parts:
        return eye_mesh_fallback(eb, r, side, "translate", axis)
    path = _path(r, fap, eb.unit[fap])
    moves = []
    for part in parts:
        n = len(part.vertices)
        moves.append(MeshMotion(part.name, np.arange(n), _rigid(path, n)))
    g = eb.g
    pupil = eb.rig.fp(r["lead"])
    d = np.linalg.norm(g.V - pupil, axis=1)
    core, fall = eb.L(r, "follow_core", "0.6 IRISD0"), eb.L(r, "follow_falloff", "1.2 IRISD0")
    w = float(r.get("lid_follow", 1.0)) * W.smoothstep(1.0 - np.maximum(d - core, 0.0) / max(fall, 1e-9))
    sclera = max((p for p in parts if p.group == groups[0]), key=lambda p: len(p.vertices))
    A = np.column_stack([2 * sclera.vertices, np.ones(len(sclera.vertices))])
    x = np.linalg.lstsq(A, (sclera.vertices ** 2).sum(axis=1), rcond=None)[0]
    centre, radius = x[:3], float(np.sqrt(x[3] + x[:3] @ x[:3]))
    ds = np.linalg.norm(g.V - centre, axis=1) - radius
    sc, sf = eb.L(r, "socket_core", "0.15 IRISD0"), eb.L(r, "socket_falloff", "0.3 IRISD0")
    w = np.maximum(w, W.smoothstep(1.0 - np.maximum(ds - sc, 0.0) / max(sf, 1e-9)) * g.main)
    side_ok = np.sign(g.V[:, 0]) == side
    w = w * side_ok          # this eye's side of the face only
    disps = [np.broadcast_to(path(a), (g.n, 3)) for a in eb._check_amps(fap)]
    w = eb._envelope(w, disps, ~g.main | ~side_ok)
    idx = np.nonzero(w > 1e-3)[0]
    if len(idx):
        ww = w[idx]
        moves.append(MeshMotion(eb.rig.skin.name, idx, _weighted(path, ww)))
    return Effect(fap, moves, borders=eb._borders(r, fap))


def _rigid(path: Callable[[float], np.ndarray], n: int) -> Callable[[float], np.ndarray]:
    """The (n, 3) motion of n points that all follow ``path`` (the eyeball)."""
    return lambda a: np.broadcast_to(path(a), (n, 3)).copy()


def _weighted(path: Callable[[float], np.ndarray], ww: np.ndarray) -> Callable[[float], np.ndarray]:
    """The (n, 3) motion of skin points following ``path`` by their weights ``ww`` (n,)."""
    return lambda a: ww[:, None] * path(a)[None, :]
