"""What every benchmark prints about the machine it ran on (imported by the scripts in this folder)."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (or the platform's processor string)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def load_average() -> str:
    """The 1, 5 and 15 minute load averages (a load above the core count: other work shared the CPUs)."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def cpu_flags() -> list[str]:
    """The CPU's SIMD flags from /proc/cpuinfo (sse4_2, avx, avx2, fma, avx512*, asimd, sve)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                have = set(line.split(":", 1)[1].split())
                return sorted(f for f in have if f in ("sse4_2", "avx", "avx2", "fma", "asimd", "sve")
                              or f.startswith("avx512"))
    except OSError:
        pass
    return []


def cache_sizes() -> dict[str, int]:
    """Per-core data caches in bytes (L1d, L2, L3) as the decoder's kernel reads them at run time."""
    from mpeg4fa.animate.kernel import cache_sizes as sizes

    return sizes()


def describe() -> str:
    """One line: CPU model, usable cores, SIMD flags, caches and the load average (what every figure needs)."""
    c = cache_sizes()
    kib = ", ".join(f"{k} {v // 1024} KiB" if v < 1024 ** 2 else f"{k} {v // 1024 ** 2} MiB" for k, v in c.items())
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        usable = os.cpu_count() or 1
    return (f"CPU: {cpu_model()}, {usable} usable cores; SIMD {' '.join(cpu_flags()) or '-'}; caches {kib}; "
            f"load average {load_average()}")
