"""The prosody layer on top of a lip-sync stream, without disturbing it.

:func:`apply_prosody` evaluates a plan at the stream's own frame times and combines it FAP by FAP:

- FAPs the stream does not set (head 48–50, gaze 23–26, usually the brows 31–38) are set;
- FAPs it sets already are added to: brows and gaze add; the eyelids (19–22, set by a wink or carried by an
  expression through a closure) close the rest of the way, ``v + b·(full − v)`` for a blink of depth b, so a
  blink over a wink never goes beyond the full closure;
- the mouth FAPs (3–18, 51–60, 44–47), FAP 1 and FAP 2 are never touched: the lip closures and the
  emoticons' expressions stay exactly as lipsync made them.
Every written value is kept inside its FAP's documented range (D10, ``spec/faps.csv``).
"""

from __future__ import annotations

import functools

import numpy as np

from ..fap.stream import FapStream
from .events import Prosody
from .generator import BROW_FAPS, GAZE_FAPS, HEAD_FAPS, LID_FAPS, Plan, plan, render
from .personality import Personality, load_personality


@functools.lru_cache(maxsize=1)
def _ranges() -> tuple[np.ndarray, np.ndarray]:
    from .. import spec

    lo, hi = np.full(68, -np.inf), np.full(68, np.inf)
    for f in spec.faps():
        if f.id > 2:
            lo[f.id - 1], hi[f.id - 1] = f.documented_range
    return lo, hi


def apply_prosody(stream: FapStream, prosody: Prosody, personality: Personality | str | None = None,
                  seed: int | None = None) -> Plan:
    """Add the visual-prosody layer of ``prosody`` to ``stream`` in place; returns the plan."""
    pl = plan(prosody, personality, seed)
    vals = render(pl, stream.times)
    lo, hi = _ranges()
    full_top = pl.personality["blink"]["close_top"]
    full_bot = pl.personality["blink"]["close_bottom"]
    for f in HEAD_FAPS + GAZE_FAPS + BROW_FAPS + LID_FAPS:
        c = f - 1
        v = vals[:, c]
        if stream.mask[:, c].any():
            base = np.where(stream.mask[:, c], stream.values[:, c].astype(np.float64), 0.0)
            if f in LID_FAPS:
                full = full_top if f in (19, 20) else full_bot
                b = v / full if full > 0 else np.zeros_like(v)
                v = base + b * np.maximum(full - base, 0.0)
            else:
                v = base + v
        stream.values[:, c] = np.clip(v, lo[c], hi[c]).astype(np.float32)
        stream.mask[:, c] = True
    return pl


def prosody_personality(value: str | None) -> Personality | None:
    """The ``--prosody`` option: ``off`` -> None, ``on``/None -> the default personality, else a shipped
    name or a personality file (checked now: a bad file is a positioned error before any work)."""
    if value is not None and str(value).lower() == "off":
        return None
    return load_personality(None if value is None or str(value).lower() == "on" else value)
