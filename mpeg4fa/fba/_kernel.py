"""The optional compiled kernel for runs of inter planes and for inter segments of the encoder (``_arith.c``, built by setup.py when a C compiler is
present; loaded with ctypes).  ``MPEG4FA_FBA_KERNEL=0`` (or ``MPEG4FA_KERNEL=0``) disables it; without it the
pure-Python decoder does the same work."""

from __future__ import annotations

import ctypes
import os
from pathlib import Path
from typing import Any

from .._data import built_libraries

KERNEL_VERSION = 2
_lib: Any = None
_error: str | None = None


def _candidates() -> list[Path]:
    """Where the built library may be (:func:`mpeg4fa._data.built_libraries`)."""
    return built_libraries(__file__, "_arith")


def load() -> Any:
    """The ctypes library, or None (:func:`unavailable_reason` says why)."""
    global _lib, _error
    if _lib is not None or _error is not None:
        return _lib
    if os.environ.get("MPEG4FA_FBA_KERNEL", os.environ.get("MPEG4FA_KERNEL", "1")) == "0":
        _error = "disabled by MPEG4FA_FBA_KERNEL=0"
        return None
    for path in _candidates():
        try:
            lib = ctypes.CDLL(str(path))
            lib.mpeg4fa_fba_version.restype = ctypes.c_int64
            if lib.mpeg4fa_fba_version() != KERNEL_VERSION:
                continue
        except OSError:
            continue
        p, i = ctypes.c_void_p, ctypes.c_int64
        lib.mpeg4fa_fba_inter.argtypes = [ctypes.c_char_p, i, p, i, i, i, p, i, p, p, p, p, i, p, p, p]
        lib.mpeg4fa_fba_inter.restype = ctypes.c_int64
        lib.mpeg4fa_fba_encode.argtypes = [i, p, i, p, p, p, i, p]
        lib.mpeg4fa_fba_encode.restype = ctypes.c_int64
        _lib = lib
        return lib
    _error = "the FBA kernel was not built (no C compiler when mpeg4fa was installed)"
    return None


def unavailable_reason() -> str | None:
    load()
    return _error if _lib is None else None


def reset() -> None:
    """Forget the loaded state (tests switch the kernel on and off)."""
    global _lib, _error
    _lib, _error = None, None
