"""``skin``: a biharmonic region around the lead point translates along the FAP direction."""

from __future__ import annotations

from typing import Any

from ..builder import Effect, EffectBuilder


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    fap = r["fap"]
    lead = eb.rig.fp(r["lead"])
    w = eb._region_weight(r, lead)
    return eb._mesh_translate(r, w, fap)
