"""Which batch backend ``backend="auto"`` runs: chosen by measurement on the machine, not by presence (issue 20).

The first ``"auto"`` decode of enough frames on a machine (or :func:`calibrate`) times, on a problem of the
decoder's shape (8192 vertices on a row-major grid, 264 morph targets each moving the 10 % of the vertices nearest
a random centre, 192 frames into one pre-touched output), the numpy GEMM path and the compiled kernel's widest
variant for this CPU with and without streaming stores, interleaved, up to three times each (a candidate more
than twice as slow as the fastest is not repeated: it cannot win), and keeps the fastest.  The result is cached
as JSON under the user cache directory (``$MPEG4FA_CACHE_DIR``, else ``$XDG_CACHE_HOME/mpeg4fa``, else
``~/.cache/mpeg4fa``), keyed by the CPU (model, flags, caches), the package version and the kernel version, so
it is measured once per machine and package version; ``calibrate(force=True)`` (``mpeg4fa bench --quick
--recalibrate``) measures again.  ``MPEG4FA_CALIBRATE=0`` skips measuring: then "auto" is the kernel's widest
variant without streaming stores where it was built, numpy otherwise (the rule before issue 20).

The choice is machine-wide: the relative speed of the two paths depends on the CPU (vector width, caches,
memory), which the problem above exercises; a model far from its shape may favour the other path, which
``backend="kernel"`` / ``"numpy"`` force.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import threading
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from . import kernel as _kernel

#: frames below which a decode does not trigger the calibration (both paths take milliseconds there)
MIN_FRAMES = 256
#: calibration problem: vertices, targets, frames
PROBLEM = (8192, 264, 192)
_lock = threading.Lock()
_choice: dict[str, Any] | None = None


def _reset_in_child() -> None:
    """After fork: a fresh lock (another thread may have held the parent's while measuring)."""
    global _lock
    _lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_reset_in_child)


def cpu_info() -> dict[str, Any]:
    """The CPU the choice holds for: {"model", "flags" (the SIMD ones: sse4_2, avx, avx2, fma, avx512*),
    "caches" (bytes: L1d, L2 per core, L3), "cpus" (usable)}."""
    model, flags = platform.processor() or "unknown CPU", list[str]()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and model in ("unknown CPU", platform.processor()):
                model = line.split(":", 1)[1].strip()
            elif line.startswith(("flags", "Features")) and not flags:
                flags = line.split(":", 1)[1].split()
    except OSError:
        pass
    simd = sorted(f for f in set(flags) if f in ("sse4_2", "avx", "avx2", "fma", "asimd", "sve")
                  or f.startswith("avx512"))
    return {"model": model, "flags": simd, "caches": _kernel.cache_sizes(), "cpus": _kernel.threads()}


def cache_dir() -> Path:
    """Where the calibration is kept: ``$MPEG4FA_CACHE_DIR``, else ``$XDG_CACHE_HOME/mpeg4fa``, else
    ``~/.cache/mpeg4fa`` (``%LOCALAPPDATA%\\mpeg4fa`` on Windows)."""
    env = os.environ.get("MPEG4FA_CACHE_DIR")
    if env:
        return Path(env)
    if os.name == "nt" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "mpeg4fa"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mpeg4fa"


def _key(info: dict[str, Any]) -> str:
    from .._version import __version__

    text = json.dumps([info["model"], info["flags"], info["caches"], info["cpus"], __version__,
                       _kernel.KERNEL_VERSION, _kernel.variants()], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_path(info: dict[str, Any] | None = None) -> Path:
    """The JSON file of this CPU and package version."""
    return cache_dir() / f"calibration-{_key(info or cpu_info())}.json"


def _problem(seed: int = 20) -> tuple[SimpleNamespace, np.ndarray, np.ndarray]:
    """The calibration's mesh (a plan-like namespace for both paths), channel amplitudes (T, channels) and a
    pre-touched output (T, 3N) float32."""
    from ..model import tables as _tab

    n, n_t, t = PROBLEM
    rng = np.random.default_rng(seed)
    # a row-major grid (vertex order with the spatial locality meshes have; what benchmarks/decode.py uses)
    side = int(np.sqrt(n))
    gy, gx = np.divmod(np.arange(n), side)
    pts = np.stack([gx / side, gy / side, np.zeros(n)], 1)
    k = max(1, n // 10)
    indices, disp = [], []
    for j in range(n_t):
        c = pts[rng.integers(n)]
        idx = np.sort(np.argsort(((pts - c) ** 2).sum(1))[:k])
        indices.append(idx.astype(np.int64))
        disp.append(rng.normal(0, 1e-3, (k, 3)))
    ch0 = (np.arange(n_t) // 4 + 2).astype(np.int64)          # 66 channels, 4 intervals each
    borders = np.array([-1000.0, -300.0, 0.0, 300.0, 1000.0])
    lo = np.tile(borders[:4], n_t // 4 + 1)[:n_t]
    hi = np.tile(borders[1:], n_t // 4 + 1)[:n_t]
    lo[::4], hi[3::4] = -np.inf, np.inf
    cp = SimpleNamespace(n_t=n_t, target_indices=indices, target_disp=disp, neutral=pts, ch0=ch0,
                         ch1=np.full(n_t, _tab.N_CHANNELS), lo=lo, hi=hi, clip0=np.clip(0.0, lo, hi),
                         scale=np.full(n_t, 1e-3))
    amp = np.zeros((t, _tab.N_CHANNELS + 1))
    amp[:, 2:68] = rng.uniform(-450, 450, (t, 66)).round()
    out = np.empty((t, 3 * n), np.float32)
    out.fill(0.0)                                        # paged in before anything is timed
    return cp, amp, out


def _numpy_runner(cp: Any, amp: np.ndarray, out: np.ndarray):   # cp: a _CoordPlan-like namespace
    from .gemm import blocks_of, fill_points

    blocks = blocks_of(cp, np.eye(3), cp.neutral.astype(np.float32))

    def run() -> None:
        w = np.clip(amp[:, cp.ch0], cp.lo, cp.hi) - cp.clip0
        fill_points(out, (w * cp.scale).astype(np.float32), blocks)

    return run


def _kernel_data(cp: SimpleNamespace) -> Any:
    params = {"ch0": cp.ch0, "ch1": np.full(cp.n_t, -1), "lo": cp.lo, "hi": cp.hi, "c0": cp.clip0,
              "scale": cp.scale}
    return _kernel.KernelData(cp.target_indices, cp.target_disp, np.eye(3), cp.neutral, params)


def measure(repeat: int = 3) -> dict[str, Any]:
    """Time every candidate (numpy; each kernel variant with and without streaming stores) on the calibration
    problem, interleaved ``repeat`` times; the result as :func:`calibrate` returns it (not cached)."""
    cp, amp, out = _problem()
    cands: dict[str, Any] = {"numpy": _numpy_runner(cp, amp, out)}
    if _kernel.available():
        kd = _kernel_data(cp)
        for v in _kernel.variants()[-1:]:          # the widest: the baseline one never beats it
            for stream in (False, True):
                if stream and not _kernel.stream_bits(v):
                    continue
                cands[f"kernel/{v}" + ("/stream" if stream else "")] = (
                    lambda v=v, stream=stream: kd.fill(out, amp, stream=stream, variant=v))
    times: dict[str, list[float]] = {name: [] for name in cands}
    t_start = time.perf_counter()
    for name, fn in cands.items():          # warm-up: page in, build lazily made tables; the first timing
        t0 = time.perf_counter()
        fn()
        times[name].append(time.perf_counter() - t0)
    for _ in range(repeat):
        lead = min((min(ts) for ts in times.values() if ts), default=None)
        for name, fn in cands.items():
            if lead is not None and min(times[name]) > 2 * lead:
                continue                    # more than twice as slow as the fastest: it cannot win
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    best = {name: min(ts) for name, ts in times.items()}
    # noise: how far the repeats of the fastest candidate spread above its best (the margin the choice has)
    fastest = min(best, key=lambda name: best[name])
    spread = {name: (float(np.median(ts)) - best[name]) / best[name] for name, ts in times.items()}
    backend, variant, stream = "numpy", None, False
    if fastest.startswith("kernel/"):
        parts = fastest.split("/")
        backend, variant, stream = "kernel", parts[1], len(parts) > 2
    numpy_t = best["numpy"]
    kernel_best = min((t for n_, t in best.items() if n_ != "numpy"), default=None)
    if backend == "kernel":
        reason = f"the kernel ({variant}{', streaming stores' if stream else ''}) took {best[fastest] * 1e3:.1f} ms " \
                 f"vs numpy's {numpy_t * 1e3:.1f} ms ({numpy_t / best[fastest]:.2f}x faster)"
    elif kernel_best is None:
        reason = f"numpy: the kernel is not available ({_kernel.unavailable_reason()})"
    else:
        reason = f"numpy took {numpy_t * 1e3:.1f} ms vs the fastest kernel's {kernel_best * 1e3:.1f} ms " \
                 f"({kernel_best / numpy_t:.2f}x slower)"
    from .._version import __version__

    n, n_t, t = PROBLEM
    return {"backend": backend, "variant": variant, "stream": stream, "reason": reason,
            "times_ms": {k: round(v * 1e3, 3) for k, v in best.items()},
            "noise": round(float(spread[fastest]), 4), "threads": _kernel.threads(),
            "problem": {"vertices": n, "targets": n_t, "frames": t}, "repeat": repeat,
            "seconds": round(time.perf_counter() - t_start, 3), "cpu": cpu_info(), "version": __version__,
            "kernel_version": _kernel.KERNEL_VERSION, "measured": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def _static() -> dict[str, Any]:
    """The rule without measuring (MPEG4FA_CALIBRATE=0, or a decode too short to calibrate for)."""
    if _kernel.available():
        v = _kernel.best_variant()
        return {"backend": "kernel", "variant": v, "stream": False, "measured": None,
                "reason": f"not measured: the kernel's widest variant ({v}) because it was built"}
    return {"backend": "numpy", "variant": None, "stream": False, "measured": None,
            "reason": f"not measured: numpy because the kernel is not available ({_kernel.unavailable_reason()})"}


def cached() -> dict[str, Any] | None:
    """This machine's calibration if it was measured already (in this process or cached on disk), else None."""
    global _choice
    if _choice is not None:
        return _choice
    try:
        got = json.loads(cache_path().read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(got, dict) or got.get("backend") not in ("kernel", "numpy") or (
            got["backend"] == "kernel" and got.get("variant") not in _kernel.variants()):
        return None
    _choice = got
    return got


def calibrate(force: bool = False) -> dict[str, Any]:
    """The backend choice of ``"auto"`` on this machine: measured now (``force``, or nothing cached) and
    cached, else read from the cache.  Returns {"backend": "kernel" | "numpy", "variant", "stream", "reason",
    "times_ms" (per candidate, best of the repeats), "noise" (relative spread of the winner's repeats), "cpu",
    "version", "measured" (UTC time; None when not measured), ...}.  A cache folder that cannot be written
    only means measuring again in the next process."""
    global _choice
    with _lock:
        if not force:
            got = cached()
            if got is not None:
                return got
        if os.environ.get("MPEG4FA_CALIBRATE", "1") == "0" and not force:
            return _static()
        got = measure()
        _choice = got
        path = cache_path(got["cpu"])
        try:
            from .._io import atomic_open

            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_open(path) as f:
                f.write(json.dumps(got, indent=1, sort_keys=True) + "\n")
        except OSError:
            pass
        return got


def choice(n_frames: int | None = None) -> dict[str, Any]:
    """What ``backend="auto"`` runs for a decode of ``n_frames``: the calibration (measured on first use when
    the decode has at least :data:`MIN_FRAMES` frames), else the cached one, else the static rule."""
    got = cached()
    if got is not None:
        return got
    if os.environ.get("MPEG4FA_CALIBRATE", "1") == "0" or (n_frames is not None and n_frames < MIN_FRAMES):
        return _static()
    return calibrate()


def forget() -> None:
    """Drop this process's remembered choice (the file stays; tests and ``--recalibrate`` use it)."""
    global _choice
    _choice = None


def resolve(backend: str, n_frames: int | None = None) -> str:
    """The batch backend that runs for ``backend``: "kernel" or "numpy"; "auto" = the faster of the two on this
    machine as measured (:func:`mpeg4fa.animate.calibrate.choice`: the first "auto" decode of at least
    ``calibrate.MIN_FRAMES`` frames measures and caches it); "kernel" without a built kernel is an
    UnsupportedError."""
    if backend == "numpy":
        return "numpy"
    if backend == "kernel":
        if _kernel.available():
            return "kernel"
        from ..errors import UnsupportedError

        raise UnsupportedError(f"backend='kernel': {_kernel.unavailable_reason()}; use backend='numpy'")
    if not _kernel.available():
        return "numpy"
    return str(choice(n_frames)["backend"])


def preferred() -> tuple[str | None, bool]:
    """(variant, streaming stores) the kernel runs with by default: the calibration's when one was measured
    (:func:`mpeg4fa.animate.calibrate.cached`), else the widest variant without streaming stores;
    ``MPEG4FA_KERNEL_VARIANT`` overrides the variant."""
    got = cached()
    env = os.environ.get("MPEG4FA_KERNEL_VARIANT")
    if got is not None and got.get("backend") == "kernel" and env is None:
        return got.get("variant"), bool(got.get("stream"))
    return _kernel.best_variant(), False
