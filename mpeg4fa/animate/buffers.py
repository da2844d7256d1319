"""A buffer pool for the decoder's large outputs (the way video decoders recycle frame buffers).

A fresh multi-GB NumPy array is paged in by the operating system on first write: on the development machine
that costs as much as the decode itself (the kernel zeroes every page).  :func:`empty` hands out arrays whose
memory comes back to the pool when the last array or view using it is garbage-collected, so the next decode
of a similar size writes into pages that are already mapped.  Only buffers of at least ``MIN_BYTES`` are
pooled, the pool keeps at most ``MPEG4FA_POOL_BYTES`` (default 2 GiB) of idle memory, and
:func:`release` gives it all back; ``MPEG4FA_POOL_BYTES=0`` disables pooling.  A new pooled buffer is an
anonymous mapping advised for transparent huge pages where the system has them (``madvise`` mode: one page
fault per 2 MiB instead of per 4 KiB, issue 20: the first decode of a process).
"""

from __future__ import annotations

import mmap
import os
import threading

import numpy as np

MIN_BYTES = 32 * 1024 * 1024
_DEFAULT_CAP = 2 * 1024 ** 3

_lock = threading.Lock()
_idle: list[np.ndarray] = []          # raw uint8 buffers, most recently returned last


def _reset_in_child() -> None:
    """After fork: a fresh lock (another thread may have held the parent's) and an empty pool."""
    global _lock
    _lock = threading.Lock()
    _idle.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_reset_in_child)


def capacity() -> int:
    """Bytes of idle memory the pool may keep (``MPEG4FA_POOL_BYTES``, default 2 GiB; 0 disables it)."""
    env = os.environ.get("MPEG4FA_POOL_BYTES")
    if env is not None and env.strip().isdigit():
        return int(env)
    return _DEFAULT_CAP


def idle_bytes() -> int:
    with _lock:
        return sum(b.nbytes for b in _idle)


def release() -> int:
    """Give every idle buffer back to the operating system; returns the bytes released."""
    with _lock:
        n = sum(b.nbytes for b in _idle)
        _idle.clear()
    return n


class _Lease:
    """Owner of one raw buffer while arrays use it (their ``base``); returns it to the pool when collected."""

    __slots__ = ("raw", "__array_interface__", "__weakref__")

    def __init__(self, raw: np.ndarray, shape: tuple[int, ...], dtype: np.dtype) -> None:
        self.raw: np.ndarray | None = raw
        self.__array_interface__ = {"shape": shape, "typestr": dtype.str, "data": (raw.ctypes.data, False),
                                    "strides": None, "version": 3}

    def __del__(self) -> None:
        raw = self.raw
        self.raw = None
        if raw is None or _lock is None:          # interpreter shutdown
            return
        cap = capacity()
        with _lock:
            _idle.append(raw)
            total = sum(b.nbytes for b in _idle)
            while _idle and total > cap:          # drop the oldest idle buffers beyond the cap
                total -= _idle.pop(0).nbytes


def empty(shape: tuple[int, ...], dtype: np.dtype | type = np.float32) -> np.ndarray:
    """Like ``np.empty(shape, dtype)`` (C order, uninitialised), from the pool when large enough."""
    dtype = np.dtype(dtype)
    shape = tuple(int(s) for s in shape)
    nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if nbytes < MIN_BYTES or capacity() <= 0:
        return np.empty(shape, dtype)
    raw = None
    with _lock:
        # the smallest idle buffer that fits and wastes at most a quarter of itself
        best = -1
        for i, b in enumerate(_idle):
            if nbytes <= b.nbytes <= nbytes + nbytes // 4 and (best < 0 or b.nbytes < _idle[best].nbytes):
                best = i
        if best >= 0:
            raw = _idle.pop(best)
    if raw is None:
        raw = _fresh(nbytes)
    return np.asarray(_Lease(raw, shape, dtype))


def _fresh(nbytes: int) -> np.ndarray:
    """A new uint8 buffer of ``nbytes``: an anonymous mapping advised for huge pages (Linux), else np.empty."""
    advice = getattr(mmap, "MADV_HUGEPAGE", None)
    if advice is None or not hasattr(mmap, "MAP_ANONYMOUS"):
        return np.empty(nbytes, np.uint8)
    try:
        mm = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
        mm.madvise(advice)
    except (OSError, ValueError):
        return np.empty(nbytes, np.uint8)
    return np.frombuffer(mm, np.uint8)          # keeps the mapping alive; unmapped when the last user goes
