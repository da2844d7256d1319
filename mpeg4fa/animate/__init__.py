"""The decoder core: FAP streams × face models → :class:`Animation` (D3–D7, D9–D11, D16, D17)."""

from __future__ import annotations

from .animation import AnimatedMesh, Animation, DeformedCoord, MorphTarget, TransformTrack
from .decoder import concat_animations, decode, decode_iter, deform_frame

__all__ = ["Animation", "AnimatedMesh", "DeformedCoord", "MorphTarget", "TransformTrack", "decode",
           "decode_iter", "deform_frame", "concat_animations"]
