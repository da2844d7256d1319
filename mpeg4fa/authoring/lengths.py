"""Recipe lengths: a number (model units) or a multiple of a raw FAPU distance such as ``"0.4 MW0"``."""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from ..errors import ValidationError

_LEN = re.compile(r"^\s*([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(IRISD0|ES0|ENS0|MNS0|MW0|mm)?\s*$")


def length(value: Any, fapu: dict[str, float], where: str) -> float:
    """A recipe length: a number (model units) or a string '0.4 MW0' (a multiple of a raw FAPU distance)."""
    if isinstance(value, bool):
        raise ValidationError(f"{where}: expected a length, got {value!r}")
    if isinstance(value, (int, float)):
        v = float(value)
    elif isinstance(value, str):
        m = _LEN.match(value)
        if not m:
            raise ValidationError(f"{where}: expected a length like '0.4 MW0' or a number, got {value!r}")
        v = float(m.group(1)) * (fapu[m.group(2)] if m.group(2) and m.group(2) != "mm" else 1.0)
    else:
        raise ValidationError(f"{where}: expected a length, got {type(value).__name__}")
    if not np.isfinite(v):
        raise ValidationError(f"{where}: length is not finite")
    return v
