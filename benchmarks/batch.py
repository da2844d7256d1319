"""Corpus-scale batch runs (issue 27), measured in this one run against the issue's goals.

Corpus: the six real streams of ../shared/realdata (Xface, VREng; when present) and generated streams
(smooth curves of 3..8 FAPs, ``--frames`` frames each) up to ``--items`` (200).  Task: ``decode`` on the
default face model to NPZ (``--no-exact``), outputs in a temporary folder (/dev/shm when there is one).

Printed:

* one process (the serial engine: every item in this process, the model loaded once), local worker
  processes (``--workers``, default 2) and a Dask LocalCluster of as many workers: wall time, the speed-up over
  one process (goal ≥ 1.7× on 2 cores) with and without the engine's start-up;
* per-item overhead of the machinery (submission, result transfer, checksums, manifest line): the engine's
  wall time − Σ item function times, per item, measured on the ``convert`` task with one worker, local and
  Dask (goal < 50 ms);
* peak memory per worker (ru_maxrss of each worker process);
* that every engine wrote the same bytes (checksums);
* the CPU model, the cores and the load average (the machine may be shared: figures under load say so).

Usage: ``python benchmarks/batch.py [--items 200] [--frames 12] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from batch_corpus import checksums, make_stream  # noqa: E402
from mpeg4fa.batch import DaskEngine, LocalEngine, SerialEngine, run_batch  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model as cpu  # noqa: E402
from _record import record  # noqa: E402

REAL = ROOT.parent / "shared" / "realdata"


def load() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def make_corpus(folder: Path, n: int, frames: int) -> list[Path]:
    out = []
    if REAL.is_dir():
        for p in sorted(REAL.rglob("*.fap"))[:n]:
            dst = folder / "real" / p.parent.name / p.name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(p, dst)
            out.append(dst)
    k = 0
    while len(out) < n:
        out.append(make_stream(folder / "gen" / f"g{k:04d}.fap", k, frames))
        k += 1
    return out


def run(engine, task: str, inputs: list[str], out: Path, options: dict) -> tuple[float, object]:
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    res = run_batch(task, inputs, out, options, engine=engine, report=False)
    return time.perf_counter() - t0, res


def per_worker_rss(res) -> dict[str, float]:
    rss: dict[str, float] = {}
    for r in res.records:
        if r.get("worker"):
            rss[r["worker"]] = max(rss.get(r["worker"], 0.0), float(r["rss_mb"] or 0))
    return rss


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--items", type=int, default=200)
    ap.add_argument("--frames", type=int, default=12, help="frames per generated stream")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    base = Path("/dev/shm") if Path("/dev/shm").is_dir() else None
    tmp = Path(tempfile.mkdtemp(prefix="mpeg4fa-batch-bench-", dir=base))
    try:
        files = make_corpus(tmp / "in", args.items, args.frames)
        n_real = sum(1 for f in files if "real" in f.parts)
        inputs = [str(tmp / "in" / "**" / "*.fap")]
        opts = {"no_exact": True}
        w = args.workers
        print(f"CPU: {cpu()}; {os.cpu_count()} cores visible, {len(os.sched_getaffinity(0))} usable; "
              f"load average before: {load()}")
        print(f"corpus: {len(files)} streams ({n_real} real from ../shared/realdata, {len(files) - n_real} "
              f"generated, {args.frames} frames each); task: decode to NPZ on the default model (--no-exact)")
        t_serial, r_serial = run(SerialEngine(), "decode", inputs, tmp / "o1", opts)
        t_local, r_local = run(LocalEngine(w), "decode", inputs, tmp / "o2", opts)
        t_dask, r_dask = run(DaskEngine(None, w), "decode", inputs, tmp / "o3", opts)
        same = (checksums(tmp / "o1" / "batch-decode.jsonl") == checksums(tmp / "o2" / "batch-decode.jsonl")
                == checksums(tmp / "o3" / "batch-decode.jsonl"))
        compute = sum(r["seconds"] for r in r_serial.records)
        print(f"one process:        {t_serial:7.2f} s  ({r_serial.done} done; Σ item time {compute:.2f} s)")
        record("batch", f"one process (serial engine), {len(files)} streams", t_serial, "s",
               detail=f"Σ item time {compute:.2f} s")
        for name, t, r in ((f"local ×{w} processes", t_local, r_local), (f"Dask LocalCluster ×{w}", t_dask, r_dask)):
            start = t - r.engine_seconds
            fn = sum(x["seconds"] for x in r.records)
            print(f"{name:20s}{t:7.2f} s  speed-up {t_serial / t:4.2f}×  (goal ≥ 1.7× on 2 cores); without the "
                  f"engine start-up ({start:.2f} s): {t_serial / r.engine_seconds:4.2f}×; Σ item time {fn:.2f} s")
            record("batch", f"{name}: speed-up over one process", t_serial / t, "×", goal=">= 1.7",
                   detail=f"{t:.2f} s; {t_serial / r.engine_seconds:.2f}× without the engine start-up of "
                   f"{start:.2f} s", summary=name.startswith("local"), fmt=".2f")
        print(f"same bytes on the three engines: {'yes' if same else 'NO'}")
        record("batch", "engines whose output bytes differ from the serial engine's", 0 if same else 1, "",
               goal="== 0", fmt=".0f")
        for name, r in (("local", r_local), ("dask", r_dask)):
            rss = per_worker_rss(r)
            print(f"peak memory per worker ({name}): " + ", ".join(f"{v:.0f} MiB" for v in sorted(rss.values())))
            if rss:
                record("batch", f"peak memory per worker ({name}), largest", max(rss.values()), "MiB",
                       detail=", ".join(f"{v:.0f}" for v in sorted(rss.values())) + " MiB")
        # per-item overhead: many tiny items on one worker (convert: ~ms of work each)
        for name, eng in (("local", LocalEngine(1)), ("Dask", DaskEngine(None, 1))):
            t_conv, r_conv = run(eng, "convert", inputs, tmp / "o4", {})
            fn = sum(r["seconds"] for r in r_conv.records)
            over = (r_conv.engine_seconds - fn) / max(1, len(r_conv.records))
            print(f"per-item overhead ({name}): {1000 * over:.1f} ms  (goal < 50 ms; convert on 1 {name} worker: "
                  f"{r_conv.engine_seconds:.2f} s for {len(r_conv.records)} items, Σ item time {fn:.2f} s)")
            record("batch", f"per-item overhead ({name}, convert on 1 worker)", 1000 * over, "ms", goal="< 50",
                   detail=f"{r_conv.engine_seconds:.2f} s for {len(r_conv.records)} items")
        print(f"load average after: {load()}  (a load above the core count means other work shared the CPUs)")
        return 0 if same else 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
