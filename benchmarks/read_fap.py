"""Benchmark of the .fap reader (mpeg4fa.fap).

1. Bulk read of a 100k-frame file (Xface-like: 48 integer FAPs per frame, one mask, LF) against
   ``numpy.loadtxt`` on the same numbers (the value lines alone, in a file of their own): ratio > 1 means
   read_fap is faster.  Also the same file with decimal values, the reference (slow) path on a slice, and
   the writer.
2. Streaming: ``iter_fap`` over a large file (``--big-mb``, default 1024) in a child process, reporting its
   peak RSS (goal: < 200 MB for 1 GB).

Run: ``python benchmarks/read_fap.py [--frames N] [--big-mb MB]`` (``--big-mb 0`` skips part 2).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mpeg4fa.fap import FapStream, format_fap, parse_fap, read_fap  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import record  # noqa: E402

XFACE_FAPS = [*range(3, 21), *range(23, 27), *range(31, 43), *range(48, 61), 63]


def make_stream(frames: int, decimals: bool, seed: int = 0) -> FapStream:
    rng = np.random.default_rng(seed)
    s = FapStream.empty(frames, fps=25.0, name="bench")
    cols = np.array(XFACE_FAPS) - 1
    v = rng.integers(-400, 400, (frames, cols.size)).astype(np.float32)
    if decimals:
        v = (v / 8 + 0.125).astype(np.float32)     # exact binary fractions: 1-4 decimals
    s.values[:, cols] = v
    s.mask[:, cols] = True
    return s


def best(fn, repeat: int = 3) -> float:
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def bulk(frames: int, tmp: Path) -> None:
    for decimals in (False, True):
        s = make_stream(frames, decimals)
        text = format_fap(s)
        p = tmp / f"bench_{int(decimals)}.fap"
        p.write_text(text)
        vals = tmp / f"values_{int(decimals)}.txt"
        vals.write_text("".join(line + "\n" for line in text.split("\n")[2::2] if line))
        t_loadtxt = best(lambda: np.loadtxt(vals, dtype=np.float64), 2)
        t_read = best(lambda: read_fap(p), 3)
        back = read_fap(p)
        assert back == s
        mb = p.stat().st_size / 1e6
        kind = "decimal" if decimals else "integer"
        print(f"[{kind}] {frames} frames, {mb:.1f} MB .fap, {vals.stat().st_size / 1e6:.1f} MB numbers")
        print(f"  read_fap        {t_read:7.3f} s  ({mb / t_read:6.1f} MB/s)")
        print(f"  numpy.loadtxt   {t_loadtxt:7.3f} s  (values only)")
        print(f"  ratio loadtxt/read_fap = {t_loadtxt / t_read:.2f}x  (>= 1: read_fap at least as fast)")
        record("read_fap", f"read_fap, {frames:,} frames × 48 {kind} FAPs ({mb:.1f} MB)", t_loadtxt / t_read,
               "× numpy.loadtxt", goal=">= 1", detail=f"{t_read:.2f} s, {mb / t_read:.0f} MB/s", summary=not decimals)
    # the reference path (exact positions) on a slice, for scale
    small = format_fap(make_stream(5000, False))
    t_fast = best(lambda: parse_fap(small), 3)
    t_slow = best(lambda: parse_fap(small, _force_slow=True), 1)
    print(f"reference path on 5000 frames: {t_slow:.3f} s vs vectorised {t_fast:.3f} s "
          f"(ratio {t_slow / t_fast:.1f}x)")
    s = make_stream(frames, False)
    t_write = best(lambda: format_fap(s), 1)
    print(f"format_fap {frames} frames (integers): {t_write:.3f} s")
    record("read_fap", "reference (per-token) path, 5000 frames", t_slow / t_fast, "× slower than the vectorised path",
           detail=f"{t_slow:.2f} s")
    record("read_fap", f"format_fap, {frames:,} frames (integers)", t_write, "s")


CHILD = r"""
def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024

import sys, time
sys.path.insert(0, {root!r})
from mpeg4fa.fap import iter_fap
t = time.perf_counter(); n = 0
for c in iter_fap({path!r}, chunk=4096):
    n += len(c)
dt = time.perf_counter() - t
print(n, dt, hwm())
"""


def streaming(big_mb: int, tmp: Path) -> None:
    p = tmp / "big.fap"
    s = make_stream(4096, False, seed=1)
    block = format_fap(s).split("\n")
    masks, tails = block[1::2], [line.split(" ", 1)[1] for line in block[2::2] if line]
    target = big_mb * 1_000_000
    frame = 0
    t0 = time.perf_counter()
    with open(p, "w") as f:
        f.write("2.1 big 25 0\n")
        size = 0
        while size < target:
            part = "".join(f"{masks[i]}\n{frame + i} {tails[i]}\n" for i in range(len(tails)))
            f.write(part)
            size += len(part)
            frame += len(tails)
    gen = time.perf_counter() - t0
    out = subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT), path=str(p))], capture_output=True,
                         text=True, check=True).stdout.split()
    n, dt, rss = int(out[0]), float(out[1]), float(out[2])
    assert n == frame
    mb = p.stat().st_size / 1e6
    print(f"iter_fap on {mb:.0f} MB ({n} frames, generated in {gen:.1f} s): {dt:.1f} s ({mb / dt:.0f} MB/s), "
          f"peak RSS {rss:.0f} MB (goal < 200 MB)")
    record("read_fap", f"iter_fap streaming {mb:,.0f} MB: peak RSS", rss, "MB", goal="< 200",
           detail=f"{mb / dt:.0f} MB/s", summary=True)
    p.unlink()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--big-mb", type=int, default=1024)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        bulk(args.frames, Path(d))
        if args.big_mb:
            streaming(args.big_mb, Path(d))


if __name__ == "__main__":
    main()
