"""The compiled batch-decode kernel (``_fill.c``): loading, per-instance layout and the threaded call.

``decode(..., backend="auto")`` uses it when the C library was built at install time (a C compiler is needed
then, nothing at run time); otherwise, or with ``backend="numpy"``, the float32 GEMM path of
:mod:`mpeg4fa.animate.plan` runs.  Both compute D3's  p_v(t) = p_v + Σ_j s_f·ℓ_j(P_t)·D_j,v  (D9: static
Transform chains folded into p and D) and agree to float32 rounding (tests/test_decode_kernel.py).

The kernel takes 16 frames as SIMD lanes and, per vertex, accumulates the (target, displacement) pairs that
move it — the tables' non-zeros, no dense basis — writing each output element once.  It holds one variant per
instruction set (:data:`VARIANTS`: AVX-512, AVX2, the compiler's baseline), chosen at run time by the CPU's
features (:func:`variants`, :func:`best_variant`) or forced (``KernelData.fill(variant=...)``,
``MPEG4FA_KERNEL_VARIANT``); its tile sizes come from the caches read at run time (:func:`cache_sizes`,
:func:`tile_sizes`).  Which backend ``"auto"`` runs is measured, not assumed: :mod:`mpeg4fa.animate.calibrate`.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .._data import built_libraries

#: must equal MPEG4FA_FILL_VERSION in _fill.c (a stale build is not used)
KERNEL_VERSION = 10
LANES = 16
#: kernel variants by number (the flags bits 1-2 of mpeg4fa_fill_amp): 1 the compiler's baseline vectors,
#: 2 AVX2 + FMA (8 lanes, 256-bit streaming stores), 3 AVX-512F (16 lanes, 512-bit streaming stores)
VARIANTS = {"generic": 1, "avx2": 2, "avx512": 3}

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
        lib.mpeg4fa_fill_amp.argtypes = [p, i, i, p, i, i, p, p, p, p, p, p, p, p, p, p, p, i, i, i, i, i, i, i]
        lib.mpeg4fa_fill_amp.restype = ctypes.c_int64
        for name in ("scratch_per_target", "stream_level", "variants", "best_variant", "max_superblock"):
            getattr(lib, f"mpeg4fa_fill_{name}").restype = ctypes.c_int64
        for name in ("variant_lanes", "stream_bits"):
            getattr(lib, f"mpeg4fa_fill_{name}").restype = ctypes.c_int64
            getattr(lib, f"mpeg4fa_fill_{name}").argtypes = [i]
        lib.mpeg4fa_deform_frame.argtypes = [p, p, i, p, i, p, p, p, p]
        lib.mpeg4fa_deform_frame.restype = ctypes.c_int64
        lib.mpeg4fa_affine_points.argtypes = [p, p, i, p]
        lib.mpeg4fa_affine_points.restype = ctypes.c_int64
        _lib, _lib_error = lib, None
        return lib
    return None


def available() -> bool:
    return load() is not None


def unavailable_reason() -> str | None:
    load()
    return _lib_error


def stream_bits(variant: str) -> int:
    """Width in bits of the streaming stores of ``variant`` (0: it has plain stores only)."""
    lib = load()
    return int(lib.mpeg4fa_fill_stream_bits(VARIANTS[variant])) if lib is not None else 0


def stream_level() -> int:
    """Streaming (non-temporal) stores the best variant has on this CPU: 2 (512-bit), 1 (256-bit) or 0 (plain
    stores; also without the kernel).  They apply where the output rows are a multiple of the vector width
    apart (meshes whose vertex count is a multiple of 16 or 8)."""
    lib = load()
    return int(lib.mpeg4fa_fill_stream_level()) if lib is not None else 0


def variants() -> list[str]:
    """The kernel variants this build runs on this CPU (names of :data:`VARIANTS`, narrowest first; [] without
    the kernel)."""
    lib = load()
    if lib is None:
        return []
    mask = int(lib.mpeg4fa_fill_variants())
    return [name for name, v in VARIANTS.items() if mask >> v & 1]


def best_variant() -> str | None:
    """The widest variant this CPU runs (what ``variant=None`` uses unless ``MPEG4FA_KERNEL_VARIANT`` names
    another one it runs); None without the kernel."""
    have = variants()
    env = os.environ.get("MPEG4FA_KERNEL_VARIANT")
    if env in have:
        return env
    return have[-1] if have else None


def _variant_number(variant: str | None) -> int:
    if variant is None:
        variant = best_variant()
    if variant not in VARIANTS:
        raise ValueError(f"unknown kernel variant {variant!r} (one of {', '.join(VARIANTS)})")
    if variant not in variants():
        from ..errors import UnsupportedError

        raise UnsupportedError(f"kernel variant {variant!r} does not run on this CPU (it runs: "
                               f"{', '.join(variants()) or 'none'})")
    return VARIANTS[variant]


def _sysfs_caches() -> dict[str, int]:
    """Per-core data cache sizes in bytes from /sys (Linux): {"L1d": .., "L2": .., "L3": ..} as found."""
    out: dict[str, int] = {}
    base = Path("/sys/devices/system/cpu/cpu0/cache")
    try:
        for d in sorted(base.glob("index*")):
            kind = (d / "type").read_text().strip()
            if kind not in ("Data", "Unified"):
                continue
            level = (d / "level").read_text().strip()
            size = (d / "size").read_text().strip().upper()
            mult = 1024 if size.endswith("K") else 1024 ** 2 if size.endswith("M") else 1
            out["L1d" if level == "1" else f"L{level}"] = int(size.rstrip("KMB")) * mult
    except (OSError, ValueError):
        pass
    return out


_caches: dict[str, int] | None = None


def cache_sizes() -> dict[str, int]:
    """The CPU's data caches as the kernel sizes its tiles by: {"L1d", "L2", "L3"} in bytes, read at run time
    (/sys on Linux, else ``os.sysconf``; 32 KiB / 512 KiB / 8 MiB where neither says)."""
    global _caches
    if _caches is None:
        found = _sysfs_caches()
        for key, name in (("L1d", "SC_LEVEL1_DCACHE_SIZE"), ("L2", "SC_LEVEL2_CACHE_SIZE"),
                          ("L3", "SC_LEVEL3_CACHE_SIZE")):
            if key not in found:
                try:
                    v = os.sysconf(name)
                    if v > 0:
                        found[key] = int(v)
                except (ValueError, OSError, AttributeError):
                    pass
        _caches = {"L1d": found.get("L1d", 32 * 1024), "L2": found.get("L2", 512 * 1024),
                   "L3": found.get("L3", 8 * 1024 ** 2)}
    return dict(_caches)


def tile_sizes(n_targets: int, pairs_per_vertex: float, caches: dict[str, int] | None = None) -> tuple[int, int]:
    """(vertices per tile, blocks per super-block) for a mesh: the weights of a super-block (n_targets × 64 B per
    16-frame block) take a quarter of the per-core L2, a tile's (target, displacement) pairs (16 B each) half of
    it; the tile a multiple of 16 vertices (64..16384), the super-block 1..64 blocks."""
    c = caches or cache_sizes()
    l2 = max(64 * 1024, int(c["L2"]))
    sb = int(np.clip((l2 // 4) // max(1, n_targets * 64), 1, 64))
    vc = int((l2 // 2) / max(1.0, pairs_per_vertex * 16.0))
    vc = int(np.clip(vc // 16 * 16, 64, 16384))
    return vc, sb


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

    def __init__(self, indices: Sequence[np.ndarray], disp: Sequence[np.ndarray], lin: np.ndarray,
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
        #: (vertices per tile, blocks per super-block) from the caches (:func:`tile_sizes`)
        self.tiles = tile_sizes(self.n_targets, self.vt.shape[0] / max(1, n))
        for a in (self.neutral, self.vptr, self.vt, self.vd):
            a.flags.writeable = False

    def _check_out(self, flat: np.ndarray) -> None:
        t = flat.shape[0]
        if flat.dtype != np.float32 or flat.ndim != 2 or flat.shape[1] != 3 * self.n_vertices \
                or (t > 1 and flat.strides[0] % 4) or (self.n_vertices and flat.strides[1] != 4):
            raise ValueError("output must be (T, 3N) float32 with contiguous rows")

    def _run(self, n_blocks: int, n_threads: int | None, call) -> list:
        """call(k, b0, b1) for thread k's block range, on the shared pool (ctypes releases the GIL); the calls'
        results."""
        n_th = max(1, min(n_threads or threads(), n_blocks))
        bounds = np.linspace(0, n_blocks, n_th + 1).round().astype(np.int64)
        if n_th == 1:
            return [call(0, 0, n_blocks)]
        global _pool
        if _pool is None or _pool._max_workers < n_th:  # noqa: SLF001
            _pool = ThreadPoolExecutor(max_workers=n_th, thread_name_prefix="mpeg4fa-fill")
        return list(_pool.map(lambda k: call(k, int(bounds[k]), int(bounds[k + 1])), range(n_th)))

    def fill(self, flat: np.ndarray, amp: np.ndarray, n_threads: int | None = None, *,
             stream: bool | None = None, variant: str | None = None, tiles: tuple[int, int] | None = None) -> bool:
        """flat (T, 3N) float32 (rows may be strided, columns contiguous) ← neutral + Σ_j w_j·D_j for every
        frame, the weights w_j = s_f·ℓ_j(P_t) computed per 16-frame block in the worker threads from the
        channel amplitudes amp (T, N_CHANNELS + 1) (D3, D5; float32 arithmetic).  ``stream``: streaming stores
        allowed (the result is the same bit for bit; tests compare them); ``variant``: one of :func:`variants`
        (variants may differ in the last float32 bit: their summation orders differ); both default to
        :func:`preferred` (the calibration's choice).  ``tiles``: (vertices per tile, blocks per super-block),
        default :attr:`tiles`.  Returns True when every point written is finite (False: one may not be; D10,
        the caller checks the points)."""
        lib = load()
        if lib is None:
            raise RuntimeError(unavailable_reason())
        if self.wp is None:
            raise ValueError("no weight parameters: built without them or no targets")
        self._check_out(flat)
        t = flat.shape[0]
        if t == 0:
            return True
        nb = (t + LANES - 1) // LANES
        amp_t = np.zeros((self.channels.shape[0], nb * LANES), np.float32)
        amp_t[:, :t] = amp[:, self.channels].T
        n_th = max(1, min(n_threads or threads(), nb))
        if variant is None:          # the plan passes the calibration's choice (calibrate.preferred)
            variant = best_variant()
        if stream is None:
            stream = False
        vnum = _variant_number(variant)
        vc, sb = tiles or self.tiles
        sb = int(min(max(1, sb), int(lib.mpeg4fa_fill_max_superblock())))
        scratch = np.empty((n_th, self.n_targets * sb * int(lib.mpeg4fa_fill_scratch_per_target())), np.float32)
        ldo = flat.strides[0] // 4 if t > 1 else 3 * self.n_vertices
        ptr = ctypes.c_void_p
        wp = self.wp
        pre = (ptr(amp_t.ctypes.data), nb * LANES, self.n_targets, ptr(wp["ch0"].ctypes.data),
               ptr(wp["ch1"].ctypes.data), ptr(wp["lo"].ctypes.data), ptr(wp["hi"].ctypes.data),
               ptr(wp["c0"].ctypes.data), ptr(wp["scale"].ctypes.data))
        post = (ptr(self.neutral.ctypes.data), ptr(self.vptr.ctypes.data), ptr(self.vt.ctypes.data),
                ptr(self.vd.ctypes.data))
        out_p = ptr(flat.ctypes.data)
        flags = (1 if stream else 0) | vnum << 1
        n_v = self.n_vertices
        return not any(self._run(nb, n_th, lambda k, b0, b1: lib.mpeg4fa_fill_amp(
            out_p, ldo, t, *pre, ptr(scratch[k].ctypes.data), *post, 0, n_v, b0, b1, flags, int(vc), sb)))
