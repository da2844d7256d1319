"""``jaw_translate`` (FAPs 14/15): the jaw and the chin skin slide."""

from __future__ import annotations

from typing import Any

from ..builder import Effect, EffectBuilder
from ..paths import _direction


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    fap = r["fap"]
    w = eb.jaw_weight(True)
    e = eb._mesh_translate(r, w, fap)
    if any(p.group == "jaw" for p in eb.rig.parts):
        e.transforms.append(("jaw", 3, _direction(r, fap) * float(r.get("amplitude", 1.0))))
    return e
