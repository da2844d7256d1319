"""Generated FAP streams for the batch tests and the benchmark (smooth curves of a few FAPs inside their
documented ranges, made with the library's writer), and helpers to read a batch folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from mpeg4fa import spec
from mpeg4fa.fap import FapStream, write_fap

MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))


def make_stream(path: Path, seed: int, frames: int = 12, fps: float = 25.0) -> Path:
    """Write a generated stream at ``path``: 3..8 low-level FAPs, sinusoids at 0.4 of their documented range."""
    rng = np.random.default_rng(seed)
    n = frames
    faps = sorted(rng.choice(np.arange(3, 69), size=int(rng.integers(3, 9)), replace=False).tolist())
    mask = np.zeros((n, 68), bool)
    vals = np.zeros((n, 68), np.float32)
    t = np.arange(n) / fps
    for f in faps:
        lo, hi = spec.fap(f).documented_range
        mid, amp = (lo + hi) / 2, 0.4 * (hi - lo) / 2
        mask[:, f - 1] = True
        vals[:, f - 1] = np.round(mid + amp * np.sin(2 * np.pi * rng.uniform(0.5, 2) * t + rng.uniform(0, 6)))
    s = FapStream(fps=fps, frame_numbers=np.arange(n, dtype=np.int64), mask=mask, values=vals,
                  viseme=np.zeros((n, 4), np.int16), expression=np.zeros((n, 6), np.int16), name=f"gen{seed}")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_fap(s, path)
    return path


def corpus(folder: Path, n: int, frames: int = 12, start: int = 0) -> list[Path]:
    """``n`` generated streams ``folder/gen_XXX.fap``."""
    return [make_stream(folder / f"gen_{k:03d}.fap", k, frames) for k in range(start, start + n)]


def records(manifest: Path) -> list[dict]:
    """Every item record line of a batch manifest, in file order (the header left out)."""
    out = []
    for line in manifest.read_text().splitlines():
        rec = json.loads(line)
        if "state" in rec:
            out.append(rec)
    return out


def checksums(manifest: Path) -> dict[str, str]:
    """id -> sha256 of the first output, from the last record of each item."""
    last = {r["id"]: r for r in records(manifest)}
    return {k: r["outputs"][0]["sha256"] for k, r in last.items() if r["state"] == "done"}


def cli(*args: str, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    """Run the installed ``mpeg4fa`` entry point."""
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    return subprocess.run([MPEG4FA, *args], capture_output=True, text=True, timeout=timeout, env=env, **kw)
