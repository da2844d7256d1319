"""Benchmark of the FBA bitstream codec (mpeg4fa.fba, issue 21).

1. Speed on a 68-FAP, 25 fps stream (``--seconds`` of animation, default 120): encode and decode with the
   pure-Python path and with the compiled kernel; ratios to real time against the goals (decode >= 100x
   pure Python, >= 1000x with the kernel; encode >= half the decode speed).  CPU seconds of this process are
   used for the ratios (the machine is shared; wall-clock figures and the load average are printed too).
2. Bit rate at the default quantisation (``DEFAULT_QUANT``, one intra plane per second) for the real .fap
   files in ../shared/realdata, the lipsync streams of its speech timings and a sustained 60 s talking-head
   stream (those timings end to end; goal: ~26 lip/jaw FAPs at 25 fps <= 2 kbit/s), with the reconstruction
   error in FAP units; the lipsync streams also at other quants.
3. Bounded memory: ``iter_fba`` over a large bitstream (``--big-mb``, default 16; 1024 for the issue's claim)
   in a child process, reporting its peak RSS (goal: < 200 MB for 1 GB).

Run: ``python benchmarks/fba.py [--seconds S] [--big-mb MB]`` (``--big-mb 0`` skips part 3).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mpeg4fa import spec  # noqa: E402
from mpeg4fa.fap import FapStream, read_fap  # noqa: E402
from mpeg4fa.fba import _kernel, encode_fba, read_fba  # noqa: E402
from mpeg4fa.fba.tables import DEFAULT_QUANT  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model  # noqa: E402
from _record import record  # noqa: E402

REALDATA = ROOT.parent / "shared" / "realdata"


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def speech_stream(seconds: float, fps: float = 25.0, seed: int = 0) -> FapStream:
    """68 FAPs moving every frame (sums of sinusoids at 30 % of each FAP's documented range)."""
    T = int(round(seconds * fps))
    rng = np.random.default_rng(seed)
    s = FapStream.empty(T, fps=fps, name="bench")
    t = np.arange(T) / fps
    for f in range(3, 69):
        amp = 0.3 * spec.fap(f).max_intra * spec.fap(f).quant_step
        s.set_fap(f, amp * np.sin(2 * np.pi * (0.3 + rng.random()) * t + rng.random()))
    return s


def part_speed(seconds: float) -> None:
    s = speech_stream(seconds)
    (data, rec), wep, cep = timed(lambda: encode_fba(s, quant=1, kernel=False))
    _, wp, cp = timed(lambda: read_fba(data, kernel=False))
    record("fba", "decode, pure Python", seconds / cp, "× real time", goal=">= 100", group="speed")
    record("fba", "encode, pure Python", seconds / cep, "× real time", goal="half the decode speed",
           detail=f"{cp / cep:.2f} × the decode speed", group="speed")
    have_k = _kernel.load() is not None
    print(f"1. speed: 68 FAPs, 25 fps, {seconds:g} s of animation, quant 1 ({len(data)} bytes, "
          f"{8 * len(data) / seconds:.0f} bit/s); load average {os.getloadavg()[0]:.1f}")
    print(f"   {'':<22}{'CPU s':>8}{'wall s':>8}{'x real time':>13}   goal")
    print(f"   {'encode, pure Python':<22}{cep:8.2f}{wep:8.2f}{seconds / cep:13.0f}   >= half the decode speed")
    print(f"   {'decode, pure Python':<22}{cp:8.2f}{wp:8.2f}{seconds / cp:13.0f}   >= 100x")
    if have_k:
        (data_k, rec_k), wek, cek = timed(lambda: encode_fba(s, quant=1))
        assert data_k == data and rec_k == rec
        r, wk, ck = timed(lambda: read_fba(data))
        assert r == rec
        print(f"   {'encode, C kernel':<22}{cek:8.2f}{wek:8.2f}{seconds / cek:13.0f}   >= half the decode speed")
        print(f"   {'decode, C kernel':<22}{ck:8.2f}{wk:8.2f}{seconds / ck:13.0f}   >= 1000x  "
              f"(one hour in {3600 * ck / seconds:.2f} s; goal <= 3.6 s)")
        print(f"   encode / decode speed: {cp / cep:.2f} (pure Python), {ck / cek:.2f} (C kernel)")
        record("fba", "decode, C kernel", seconds / ck, "× real time", goal=">= 1000", group="speed",
               detail=f"one hour in {3600 * ck / seconds:.2f} s", summary=True)
        record("fba", "encode, C kernel", seconds / cek, "× real time", goal="half the decode speed",
               detail=f"{ck / cek:.2f} × the decode speed", group="speed")
    else:
        print(f"   C kernel not available: {_kernel.unavailable_reason()}")
        print(f"   encode / decode speed (pure Python): {cp / cep:.2f}")


def error_fapu(s: FapStream, rec: FapStream) -> tuple[float, float]:
    m = s.mask.copy()
    m[:, :2] = False
    d = np.abs(rec.values.astype(np.float64) - s.values.astype(np.float64))[m]
    return (float(d.max()), float(np.sqrt(np.mean(d ** 2)))) if d.size else (0.0, 0.0)


def rate_row(label: str, s: FapStream, quant: int, goal: str | None = None, summary: bool = False) -> float:
    data, rec = encode_fba(s, quant=quant)
    assert read_fba(data) == rec
    mx, rms = error_fapu(s, rec)
    n = int(s.mask[:, 2:].any(axis=0).sum())
    rate = 8 * len(data) / s.duration
    print(f"   {label:<34}{n:5d}{s.fps:6g}{s.duration:8.2f}{quant:6d}{len(data):8d}{rate:9.0f}{mx:9.1f}{rms:8.2f}")
    record("fba", f"{label}, quant {quant}", rate, "bit/s", goal=goal, group="rate", summary=summary,
           detail=f"{n} FAPs, {s.fps:g} fps, {s.duration:.1f} s; error max {mx:.1f}, rms {rms:.1f} FAPU")
    return rate


def sustained_timings(seconds: float):
    """The real speech timings of ../shared/realdata/speech end to end (0.3 s pauses) up to ``seconds``."""
    from mpeg4fa.speech import Timings, read_timings

    ts = [read_timings(p) for p in sorted((REALDATA / "speech").glob("*.json"))]
    labels: list[str] = []
    start: list[float] = []
    end: list[float] = []
    t0 = 0.0
    while t0 < seconds:
        for t in ts:
            labels += list(t.labels)
            start += [x + t0 for x in t.start]
            end += [x + t0 for x in t.end]
            t0 = end[-1] + 0.3
    return Timings(labels, start, end, alphabet=ts[0].alphabet)


def part_rate() -> None:
    print(f"2. bit rate (one intra plane per second; error = |reconstructed - input| in FAP units; default quant "
          f"{DEFAULT_QUANT})")
    print(f"   {'stream':<34}{'FAPs':>5}{'fps':>6}{'s':>8}{'quant':>6}{'bytes':>8}{'bit/s':>9}{'max err':>9}"
          f"{'rms':>8}")
    if not REALDATA.is_dir():
        print(f"   {REALDATA} not found: skipped")
        return
    for p in sorted(REALDATA.glob("*/*.fap")):
        rate_row(f"{p.parent.name}/{p.name}", read_fap(p), DEFAULT_QUANT)
    from mpeg4fa.speech import lipsync, read_timings

    for p in sorted((REALDATA / "speech").glob("*.json")):
        rate_row(f"lipsync {p.stem}", lipsync(read_timings(p), fps=25.0), DEFAULT_QUANT, goal="<= 2000")
    s = lipsync(sustained_timings(60.0), fps=25.0)
    worst = 0.0
    for q in sorted({1, 4, 8, DEFAULT_QUANT, 31}):
        r = rate_row("lipsync 60 s (speech timings end to end)", s, q,
                     goal="<= 2000" if q == DEFAULT_QUANT else None, summary=q == DEFAULT_QUANT)
        worst = r if q == DEFAULT_QUANT else worst
    print(f"   sustained talking head at the default quant {DEFAULT_QUANT}: {worst:.0f} bit/s "
          f"({'meets' if worst <= 2000 else 'misses'} the 2 kbit/s goal)")


def make_big(path: Path, megabytes: float) -> int:
    """A large valid bitstream: one encoded block of 10 s (an intra plane each second) after a plane start
    code, repeated; returns the number of planes."""
    s = speech_stream(10.0, seed=3)
    data, _ = encode_fba(s, quant=1)
    block = (0x000001BB).to_bytes(4, "big") + data[4:-4]
    reps = max(1, int(megabytes * 1e6 // len(block)))
    with open(path, "wb") as f:
        f.write(data[:4])
        for _ in range(reps):
            f.write(block)
        f.write(data[-4:])
    return reps * s.n_frames


CHILD = """
import sys, time, resource
sys.path.insert(0, {root!r})
from mpeg4fa.fba import iter_fba
t0 = time.perf_counter(); c0 = time.process_time(); n = 0
for part in iter_fba({path!r}, chunk=2048):
    n += part.n_frames
print(n, time.perf_counter() - t0, time.process_time() - c0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def part_memory(megabytes: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.fba"
        planes = make_big(path, megabytes)
        size = path.stat().st_size
        out = subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT), path=str(path))],
                             capture_output=True, text=True, check=True).stdout.split()
        n, wall, cpu, rss_kb = int(out[0]), float(out[1]), float(out[2]), int(out[3])
        assert n == planes, (n, planes)
        print(f"3. iter_fba over {size / 1e6:.1f} MB ({n} planes, {n / 25 / 3600:.2f} h at 25 fps): {wall:.1f} s wall, "
              f"{cpu:.1f} s CPU, peak RSS {rss_kb / 1024:.0f} MB (goal: < 200 MB for 1 GB)")
        record("fba", f"iter_fba over {size / 1e6:.0f} MB: peak RSS", rss_kb / 1024, "MB", goal="< 200",
               group="memory", detail=f"{n / 25 / 3600:.1f} h at 25 fps, {cpu:.1f} s CPU")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0, help="animation length for part 1")
    ap.add_argument("--big-mb", type=float, default=16.0, help="size of the part-3 stream (0: skip)")
    args = ap.parse_args()
    print(f"CPU: {cpu_model()} ({os.cpu_count()} logical cores); Python {platform.python_version()}")
    part_speed(args.seconds)
    part_rate()
    if args.big_mb > 0:
        part_memory(args.big_mb)
    return 0


if __name__ == "__main__":
    sys.exit(main())
