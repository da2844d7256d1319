"""The compiled batch-decode kernel (``_fill.c``): loading, per-instance layout and the threaded call.

``decode(..., backend="auto")`` uses it when the C library was built at install time (a C compiler is needed
then, nothing at run time); otherwise, or with ``backend="numpy"``, the float32 GEMM path of
:mod:`mpeg4fa.animate.plan` runs.  Both compute D3's  p_v(t) = p_v + Σ_j s_f·ℓ_j(P_t)·D_j,v  (D9: static
Transform chains folded into p and D) and agree to float32 rounding (tests/test_decode_kernel.py).

The kernel takes 16 frames as SIMD lanes and, per vertex, accumulates the (target, displacement) pairs that
move it — the tables' non-zeros, no dense basis — writing each output element once.
"""

from __future__ import annotations

import ctypes
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .._data import built_libraries

#: must equal MPEG4FA_FILL_VERSION in _fill.c (a stale build is not used)
KERNEL_VERSION = 8
LANES = 16

_lib: Any = None
_lib_error: str | None = None
_pool: ThreadPoolExecutor | None = None


def _forget_pool_in_child() -> None:
    """A forked child has no worker threads: it must not reuse the parent's executor (it would wait forever)."""
    global _pool
    _pool = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool_in_child)


def _candidates() -> list[Path]:
    """Where the built library may be (:func:`mpeg4fa._data.built_libraries`)."""
    return built_libraries(__file__, "_fill")


def load() -> Any:
    """The ctypes library, or None (reason in :func:`unavailable_reason`).  ``MPEG4FA_KERNEL=0`` disables it."""
    global _lib, _lib_error
    if _lib is not None or _lib_error is not None:
        return _lib
    if os.environ.get("MPEG4FA_KERNEL", "1") == "0":
        _lib_error = "disabled by MPEG4FA_KERNEL=0"
        return None
    found = _candidates()
    if not found:
        _lib_error = "the C kernel was not built (no C compiler when mpeg4fa was installed)"
        return None
    for path in found:
        try:
            lib = ctypes.CDLL(str(path))
            lib.mpeg4fa_fill_version.restype = ctypes.c_int64
            if lib.mpeg4fa_fill_version() != KERNEL_VERSION or lib.mpeg4fa_fill_lanes() != LANES:
                _lib_error = f"{path} is a stale build (version {lib.mpeg4fa_fill_version()})"
                continue
        except (OSError, AttributeError) as e:
            _lib_error = f"{path}: {e}"
            continue
        p, i = ctypes.c_void_p, ctypes.c_int64
        lib.mpeg4fa_fill_amp.argtypes = [p, i, i, p, i, i, p, p, p, p, p, p, p, p, p, p, p, i, i, i, i, i]
        lib.mpeg4fa_fill_amp.restype = None
        lib.mpeg4fa_fill_scratch_per_target.restype = ctypes.c_int64
        lib.mpeg4fa_fill_stream_level.restype = ctypes.c_int64
        _lib, _lib_error = lib, None
        return lib
    return None


def available() -> bool:
    return load() is not None


def unavailable_reason() -> str | None:
    load()
    return _lib_error


def resolve(backend: str) -> str:
    """The batch backend that runs for ``backend``: "kernel" or "numpy" ("auto" = the kernel when it was built);
    "kernel" without a built kernel is an UnsupportedError."""
    if backend == "numpy":
        return "numpy"
    if available():
        return "kernel"
    if backend == "kernel":
        from ..errors import UnsupportedError

        raise UnsupportedError(f"backend='kernel': {unavailable_reason()}; use backend='numpy'")
    return "numpy"


def stream_level() -> int:
    """Streaming (non-temporal) stores the kernel uses on this CPU: 2 (512-bit), 1 (256-bit) or 0 (plain
    stores; also without the kernel).  They apply where the output rows are a multiple of 64 bytes apart,
    i.e. meshes whose vertex count is a multiple of 16."""
    lib = load()
    return int(lib.mpeg4fa_fill_stream_level()) if lib is not None else 0


def threads() -> int:
    """Worker threads: ``MPEG4FA_THREADS`` or the CPUs this process may use."""
    env = os.environ.get("MPEG4FA_THREADS")
    if env and env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class KernelData:
    """One mesh instance's static layout for ``mpeg4fa_fill_amp`` (see _fill.c): per vertex the (target, D) pairs of
    every FaceDefMesh interval that moves it, with D rotated by the instance's static linear part ``lin`` (3, 3)
    and the neutral points (N, 3) already in the instance's output frame (D9)."""

    def __init__(self, indices: list[np.ndarray], disp: list[np.ndarray], lin: np.ndarray,
                 neutral: np.ndarray, weight_params: dict[str, np.ndarray] | None = None) -> None:
        n = neutral.shape[0]
        # per target, for mpeg4fa_fill_amp: channels (ch1 −1: none), borders (±inf outer under "extrapolate"),
        # c0 = clip(0, lo, hi) and the unit s_f (D3, D5)
        self.wp = None
        if weight_params is not None and len(indices):
            ch0 = np.asarray(weight_params["ch0"], np.int64)
            ch1 = np.asarray(weight_params["ch1"], np.int64)
            # only the channels some target reads are handed to the kernel (rows of its amplitude block)
            self.channels = np.unique(np.concatenate([ch0, ch1[ch1 >= 0]]))
            self.wp = {"ch0": np.searchsorted(self.channels, ch0).astype(np.int32),
                       "ch1": np.where(ch1 >= 0, np.searchsorted(self.channels, np.maximum(ch1, 0)), -1
                                       ).astype(np.int32),
                       **{k: np.ascontiguousarray(weight_params[k], np.float32)
                          for k in ("lo", "hi", "c0", "scale")}}
        self.n_vertices = n
        self.n_targets = len(indices)
        self.neutral = np.ascontiguousarray(neutral, np.float32).reshape(-1)
        if self.n_targets:
            v_all = np.concatenate([np.asarray(i, np.int64) for i in indices])
            t_all = np.repeat(np.arange(self.n_targets, dtype=np.int64), [len(i) for i in indices])
            d_all = np.concatenate([np.asarray(d, np.float64).reshape(-1, 3) for d in disp]) @ np.asarray(lin).T
            srt = np.lexsort((t_all, v_all))                      # vertex-major, targets in order
            self.vt = t_all[srt].astype(np.int32)
            self.vd = np.ascontiguousarray(d_all[srt], np.float32)
            counts = np.bincount(v_all, minlength=n)
        else:
            self.vt = np.zeros(0, np.int32)
            self.vd = np.zeros((0, 3), np.float32)
            counts = np.zeros(n, np.int64)
        self.vptr = np.zeros(n + 1, np.int64)
        np.cumsum(counts, out=self.vptr[1:])

    def _check_out(self, flat: np.ndarray) -> None:
        t = flat.shape[0]
        if flat.dtype != np.float32 or flat.ndim != 2 or flat.shape[1] != 3 * self.n_vertices \
                or (t > 1 and flat.strides[0] % 4) or (self.n_vertices and flat.strides[1] != 4):
            raise ValueError("output must be (T, 3N) float32 with contiguous rows")

    def _run(self, n_blocks: int, n_threads: int | None, call) -> None:
        """call(k, b0, b1) for thread k's block range, on the shared pool (ctypes releases the GIL)."""
        n_th = max(1, min(n_threads or threads(), n_blocks))
        bounds = np.linspace(0, n_blocks, n_th + 1).round().astype(np.int64)
        if n_th == 1:
            call(0, 0, n_blocks)
            return
        global _pool
        if _pool is None or _pool._max_workers < n_th:  # noqa: SLF001
            _pool = ThreadPoolExecutor(max_workers=n_th, thread_name_prefix="mpeg4fa-fill")
        list(_pool.map(lambda k: call(k, int(bounds[k]), int(bounds[k + 1])), range(n_th)))

    def fill(self, flat: np.ndarray, amp: np.ndarray, n_threads: int | None = None, *,
             stream: bool | int = True) -> None:
        """flat (T, 3N) float32 (rows may be strided, columns contiguous) ← neutral + Σ_j w_j·D_j for every
        frame, the weights w_j = s_f·ℓ_j(P_t) computed per 16-frame block in the worker threads from the
        channel amplitudes amp (T, N_CHANNELS + 1) (D3, D5; float32 arithmetic).  ``stream=False`` forbids
        the streaming stores, ``stream=1`` allows only the 256-bit ones (the result is the same; tests
        compare them)."""
        lib = load()
        if lib is None:
            raise RuntimeError(unavailable_reason())
        if self.wp is None:
            raise ValueError("no weight parameters: built without them or no targets")
        self._check_out(flat)
        t = flat.shape[0]
        if t == 0:
            return
        nb = (t + LANES - 1) // LANES
        amp_t = np.zeros((self.channels.shape[0], nb * LANES), np.float32)
        amp_t[:, :t] = amp[:, self.channels].T
        n_th = max(1, min(n_threads or threads(), nb))
        scratch = np.empty((n_th, self.n_targets * int(lib.mpeg4fa_fill_scratch_per_target())), np.float32)
        ldo = flat.strides[0] // 4 if t > 1 else 3 * self.n_vertices
        ptr = ctypes.c_void_p
        wp = self.wp
        pre = (ptr(amp_t.ctypes.data), nb * LANES, self.n_targets, ptr(wp["ch0"].ctypes.data),
               ptr(wp["ch1"].ctypes.data), ptr(wp["lo"].ctypes.data), ptr(wp["hi"].ctypes.data),
               ptr(wp["c0"].ctypes.data), ptr(wp["scale"].ctypes.data))
        post = (ptr(self.neutral.ctypes.data), ptr(self.vptr.ctypes.data), ptr(self.vt.ctypes.data),
                ptr(self.vd.ctypes.data))
        out_p = ptr(flat.ctypes.data)
        flags = 0 if stream is False else 1 if stream is True else 1 | (int(stream) & 3) << 1
        self._run(nb, n_th, lambda k, b0, b1: lib.mpeg4fa_fill_amp(out_p, ldo, t, *pre, ptr(scratch[k].ctypes.data),
                                                                    *post, 0, self.n_vertices, b0, b1,
                                                                    flags))
