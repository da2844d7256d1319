"""The registry of effect kinds: one module per recipe ``kind`` (``facedefs/faps.toml``, docs/model.md "Recipes").

Each module has ``build(eb, r) -> Effect``: what one FAP's resolved recipe ``r`` does to the rig, built with the
shared helpers of :class:`~mpeg4fa.authoring.builder.EffectBuilder` ``eb`` (weights, fold-free envelopes,
interval borders).  :data:`KINDS` is the one table: the recipes are checked against its names
(:mod:`mpeg4fa.authoring.recipes`) and :func:`build` dispatches through it.  A new kind is a new module here and
one line in the table.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ...errors import ValidationError
from ..builder import Effect, EffectBuilder
from . import (
    band,
    eyeball_rotate,
    eyeball_thrust,
    eyelid,
    head_rotate,
    jaw_rotate,
    jaw_translate,
    lip,
    pupil,
    skin,
    tongue,
    tongue_roll,
)

KindBuilder = Callable[[EffectBuilder, dict[str, Any]], Effect]

#: recipe kind -> its builder (the order is the one docs/model.md lists them in)
KINDS: dict[str, KindBuilder] = {
    "skin": skin.build,
    "band": band.build,
    "lip": lip.build,
    "jaw_rotate": jaw_rotate.build,
    "jaw_translate": jaw_translate.build,
    "eyelid": eyelid.build,
    "eyeball_rotate": eyeball_rotate.build,
    "eyeball_thrust": eyeball_thrust.build,
    "pupil": pupil.build,
    "tongue": tongue.build,
    "tongue_roll": tongue_roll.build,
    "head_rotate": head_rotate.build,
}


def build(eb: EffectBuilder, r: dict[str, Any]) -> Effect:
    """The :class:`Effect` of one resolved recipe ``r`` (its ``kind`` picks the builder in :data:`KINDS`)."""
    try:
        fn = KINDS[r["kind"]]
    except KeyError:
        raise ValidationError(f"FAP {r.get('fap')}: unknown recipe kind {r.get('kind')!r}; "
                              f"expected one of {', '.join(KINDS)}") from None
    return fn(eb, r)
