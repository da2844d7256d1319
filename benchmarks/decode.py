"""Decoder speed (issues 5 and 20): every goal printed against its figure, measured in this one run, with the CPU.

Model: 10k vertices, one FaceDefTables for each of the 66 low-level FAPs, 4 intervals each, every table moving
the 10 % of vertices nearest a random centre (``mpeg4fa.testing.faces.synthetic_face``).  Stream: 10k frames,
all 66 FAPs transmitted in every frame.

* the roofline: max(output bytes ÷ memory bandwidth, table flops ÷ float32 GEMM rate), the bandwidth the fastest
  of a one-thread copy, a streaming fill (libc memset: non-temporal stores at this size) and an all-threads fill,
  the flops 2 × T × Σ_targets 3·K (the tables' non-zeros), all measured here;
* pooled batch decode (output pages recycled by the buffer pool) with ``backend="auto"`` (what the calibration
  chose, ``mpeg4fa bench --quick``), the kernel and numpy: goal ≤ 2 × the roofline; auto never slower than the
  slower backend;
* the decode of a fresh process as a one-shot ``mpeg4fa decode`` runs it (chunks of 1024 frames; fresh output
  pages for the first chunks, recycled after): goal ≤ 3 × the roofline; the whole stream as one fresh array, and
  the whole one-shot CLI (start-up, model, stream, decode, write) for the record;
* ``FaceModel.deform`` with all 66 FAPs on the DEFAULT model (20,711 vertices, 6 Transforms): goal < 1 ms;
* chunked decode to an .npz file: peak memory (bounded by a few chunks, not the stream) and whether writing
  overlaps decoding (chunked write time < decode time + write time);
* the plain-loop reference decoder on a frame subset: speed-up and the largest difference.

``--json PATH`` writes the figures as JSON too.  Usage: ``python benchmarks/decode.py [--frames 10000]
[--vertices 10000] [--json figures.json]``.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py

from _machine import cache_sizes, cpu_flags, cpu_model, describe, load_average  # noqa: E402
from _record import record  # noqa: E402
from mpeg4fa import decode  # noqa: E402
from mpeg4fa.animate import buffers, calibrate, kernel  # noqa: E402
from mpeg4fa.animate.plan import plan_for  # noqa: E402
from mpeg4fa.animate.reference import reference_decode  # noqa: E402
from mpeg4fa.fap.stream import FapStream  # noqa: E402
from mpeg4fa.model import FaceModel, load_model  # noqa: E402
from mpeg4fa.testing.faces import synthetic_face  # noqa: E402


def best(fn, repeat: int = 3) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def bandwidths() -> dict[str, float]:
    """Bytes per second written: one-thread np.copyto, one-thread libc memset (streaming stores at this size) and
    memset from every thread on its own slice (ctypes releases the GIL), into pre-touched 256 MiB buffers."""
    a = np.ones(64 * 1024 * 1024, np.float32)
    b = np.zeros_like(a)
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    libc.memset.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t]
    out = {"copy": a.nbytes / best(lambda: np.copyto(b, a), 5),
           "stream_fill": b.nbytes / best(lambda: libc.memset(b.ctypes.data, 0, b.nbytes), 5)}
    n = kernel.threads()
    bounds = np.linspace(0, b.nbytes, n + 1).astype(np.int64) // 64 * 64

    def all_threads() -> None:
        ts = [threading.Thread(target=libc.memset, args=(b.ctypes.data + int(bounds[k]), 0,
                                                         int(bounds[k + 1] - bounds[k]))) for k in range(n)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    out["all_threads_fill"] = b.nbytes / best(all_threads, 5)
    return out


def gemm_rate() -> float:
    """float32 GEMM flops per second (2048³, best of 3)."""
    n = 2048
    a = np.random.default_rng(0).random((n, n), dtype=np.float32)
    b = np.random.default_rng(1).random((n, n), dtype=np.float32)
    a @ b
    return 2.0 * n ** 3 / best(lambda: a @ b, 3)


#: the fresh processes' common start: the synthetic model and the random stream (FAPs 3..68, T frames)
SETUP = """
import os, sys, threading, time, numpy as np
sys.path.insert(0, {root!r})
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import synthetic_face
model = FaceModel.from_scene(synthetic_face({n}))
rng = np.random.default_rng(7)
st = FapStream.empty({t}, 25.0)
for f in range(3, 69):
    st.set_fap(f, rng.uniform(-450, 450, {t}).round())
"""

FRESH = SETUP + """
from mpeg4fa import decode
from mpeg4fa.animate import buffers, decode_iter
decode(model, FapStream.empty(2), range_check="lenient")
t0 = time.perf_counter()
for c in decode_iter(model, st, chunk=1024, range_check="lenient", exact=False):   # what `mpeg4fa decode` runs
    backend = c.meta["backend"]
t_chunked = time.perf_counter() - t0
del c
buffers.release()
t0 = time.perf_counter()
a = decode(model, st, range_check="lenient", exact=False)
print(t_chunked, time.perf_counter() - t0, backend)
"""

CHUNKED = SETUP + """
from mpeg4fa.animate import decode_iter
from mpeg4fa.export import write
list(decode_iter(model, FapStream.empty(2), range_check="lenient"))
page = os.sysconf("SC_PAGE_SIZE")
rss = lambda: int(open("/proc/self/statm").read().split()[1]) * page
peak = [0]
done = threading.Event()
def sample():
    while not done.is_set():
        peak[0] = max(peak[0], rss())
        time.sleep(0.005)
base = rss()
threading.Thread(target=sample, daemon=True).start()
t0 = time.perf_counter()
for c in decode_iter(model, st, chunk={chunk}, exact=False, range_check="lenient"):
    pass
t_decode = time.perf_counter() - t0
t0 = time.perf_counter()
write(decode_iter(model, st, chunk={chunk}, exact=False, range_check="lenient"), {out!r})
t_both = time.perf_counter() - t0
done.set()
one = next(decode_iter(model, st, chunk={chunk}, exact=False, range_check="lenient"))
one.meta["n_frames_total"] = -(-{t} // {chunk}) * {chunk}
def same(k):
    for i in range(k):
        yield one
t0 = time.perf_counter()
write(same(-(-{t} // {chunk})), {out!r} + ".w.npz")
t_write = time.perf_counter() - t0
print(t_decode, t_both, t_write, peak[0] - base)
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--vertices", type=int, default=10_000)
    ap.add_argument("--ref-frames", type=int, default=2)
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = ap.parse_args()
    fig: dict = {"cpu": {"model": cpu_model(), "flags": cpu_flags(), "caches": cache_sizes(),
                         "threads": kernel.threads()}, "load_before": load_average()}
    print(describe())
    t0 = time.perf_counter()
    scene = synthetic_face(args.vertices)
    model = FaceModel.from_scene(scene)
    t_build = time.perf_counter() - t0
    rng = np.random.default_rng(7)
    st = FapStream.empty(args.frames, 25.0)
    for f in range(3, 69):
        st.set_fap(f, rng.uniform(-450, 450, args.frames).round())
    ct = model.targets[0]
    nnz3 = 3 * sum(int(i.shape[0]) for i in ct.indices)
    n = model.coords[0].neutral.shape[0]
    table_flops = 2.0 * args.frames * nnz3
    out_bytes = args.frames * n * 3 * 4
    cal = calibrate.calibrate()
    backends = (["kernel", "numpy"] if kernel.available() else ["numpy"]) + ["auto"]
    for b in backends:   # compile the plan and each backend's layout (not timed below)
        decode(model, FapStream.empty(2), range_check="lenient", backend=b)
    # the machine may be shared: bandwidths, GEMM rate and each decode three times, interleaved; keep the best
    bws: dict[str, float] = {}
    gemm = 0.0
    times = {b: float("inf") for b in backends}
    for _ in range(3):
        for k, v in bandwidths().items():
            bws[k] = max(bws.get(k, 0.0), v)
        gemm = max(gemm, gemm_rate())
        for b in backends:
            time.sleep(0.3)      # let BLAS worker threads (they spin after a GEMM) go idle before timing
            t0 = time.perf_counter()
            decode(model, st, range_check="lenient", backend=b, exact=False)
            times[b] = min(times[b], time.perf_counter() - t0)
    bw = max(bws.values())
    mem_term, flop_term = out_bytes / bw, table_flops / gemm
    roof = max(mem_term, flop_term)
    auto_ran = cal["backend"]
    slower = max(times[b] for b in backends if b != "auto")
    noise = float(cal.get("noise") or 0.0)
    print(f"model: {n} vertices, {len(ct)} targets (66 FAPs x 4 intervals), build {t_build:.2f} s; stream "
          f"{args.frames} frames, output {out_bytes / 1e9:.2f} GB, table {table_flops / 1e9:.2f} GFLOP")
    print("memory: " + ", ".join(f"{k.replace('_', ' ')} {v / 1e9:.2f} GB/s" for k, v in bws.items())
          + f" -> {bw / 1e9:.2f} GB/s; float32 GEMM {gemm / 1e9:.1f} GFLOP/s")
    print(f"roofline: max({mem_term:.3f} s memory, {flop_term:.3f} s flops) = {roof:.3f} s")
    print(f"auto runs {auto_ran}" + (f" ({cal['variant']}{', streaming' if cal.get('stream') else ''})"
                                     if auto_ran == "kernel" else "") + f": {cal['reason']}")
    for b in backends:
        print(f"  pooled batch decode, {b:6s}: {times[b]:.3f} s -> {times[b] / roof:5.2f} x roofline")
    ok_pooled = times["auto"] / roof <= 2.0
    ok_auto = times["auto"] <= slower * (1 + max(noise, 0.05))
    print(f"GOAL pooled batch decode <= 2 x roofline: {times['auto'] / roof:.2f} x ({'met' if ok_pooled else 'NOT met'})")
    print(f"GOAL auto never slower than the slower backend beyond noise: auto {times['auto']:.3f} s vs slower "
          f"{slower:.3f} s, noise {100 * noise:.0f} % ({'met' if ok_auto else 'NOT met'})")
    record("decode", "roofline (10k vertices, 10k frames, 66 FAPs)", roof, "s",
           detail=f"max({mem_term:.3f} s memory at {bw / 1e9:.2f} GB/s, {flop_term:.3f} s flops at "
                  f"{gemm / 1e9:.1f} GFLOP/s)", group="speed", fmt=".3f")
    for b in backends:
        record("decode", f"pooled batch decode, {b}" + (f" (ran {auto_ran})" if b == "auto" else ""),
               times[b] / roof, "× roofline", goal="<= 2" if b == "auto" else None,
               detail=f"{times[b]:.3f} s", group="speed", summary=b == "auto", fmt=".2f")
    record("decode", "auto vs the slower backend", times["auto"] / slower, "× its time",
           goal=f"<= {1 + max(noise, 0.05):.2f}", detail=f"auto {times['auto']:.3f} s, slower {slower:.3f} s, "
           f"noise {100 * noise:.0f} %", group="speed", fmt=".2f")
    fig.update(roofline_s=roof, memory_term_s=mem_term, flops_term_s=flop_term, bandwidth=bws, gemm_flops=gemm,
               pooled_s=times, auto=auto_ran, auto_variant=cal.get("variant"))

    # the first decode of a fresh process (fresh output pages), and the whole one-shot CLI
    buffers.release()
    r = subprocess.run([sys.executable, "-c", FRESH.format(root=str(ROOT), n=args.vertices, t=args.frames)],
                       capture_output=True, text=True, timeout=600)
    t_fresh, t_whole = (float(x) for x in r.stdout.split()[:2]) if r.returncode == 0 else (float("nan"),) * 2
    ok_fresh = t_fresh / roof <= 3.0
    print(f"GOAL one-shot decode in a fresh process (chunks of 1024 frames, as `mpeg4fa decode` runs it) <= 3 x "
          f"roofline: {t_fresh:.3f} s -> {t_fresh / roof:.2f} x ({'met' if ok_fresh else 'NOT met'}); the whole "
          f"stream as one fresh {out_bytes / 1e9:.2f} GB array: {t_whole:.3f} s -> {t_whole / roof:.2f} x")
    record("decode", "one-shot decode in a fresh process (chunks of 1024 frames)", t_fresh / roof, "× roofline",
           goal="<= 3", detail=f"{t_fresh:.3f} s", group="speed", summary=True, fmt=".2f")
    record("decode", f"the whole stream as one fresh {out_bytes / 1e9:.2f} GB array", t_whole / roof, "× roofline",
           detail=f"{t_whole:.3f} s", group="speed", fmt=".2f")
    fig.update(fresh_chunked_s=t_fresh, fresh_whole_s=t_whole)
    with tempfile.TemporaryDirectory(dir="/dev/shm" if Path("/dev/shm").is_dir() else None) as tmp:
        from mpeg4fa.fap import write_fap
        from mpeg4fa.scene import save

        save(scene, Path(tmp) / "m.wrl")
        write_fap(st, Path(tmp) / "s.fap")
        t0 = time.perf_counter()
        r = subprocess.run([str(Path(sys.executable).with_name("mpeg4fa")), "decode", str(Path(tmp) / "s.fap"),
                            "-m", str(Path(tmp) / "m.wrl"), "-o", str(Path(tmp) / "o.npz"), "--no-exact", "--json",
                            "--no-progress", "-q", "--range-check", "lenient"], capture_output=True, text=True)
        t_cli = time.perf_counter() - t0
        ran = json.loads(r.stdout).get("backend") if r.returncode == 0 else f"failed: {r.stderr[-200:]}"
        print(f"  one-shot CLI (start-up, model, stream, decode, write {out_bytes / 1e9:.2f} GB npz): {t_cli:.2f} s "
              f"({t_cli / roof:.1f} x roofline; JSON backend: {ran})")
        record("decode", f"one-shot CLI (start-up, model, stream, decode, write {out_bytes / 1e9:.2f} GB npz)",
               t_cli, "s", detail=f"{t_cli / roof:.1f} × roofline; backend {ran}", group="speed")
        fig["cli_s"] = t_cli
        # chunked decode to a file: memory bounded, writing overlapping decoding
        chunk = 1024
        r = subprocess.run([sys.executable, "-c", CHUNKED.format(root=str(ROOT), n=args.vertices, t=args.frames,
                                                                 chunk=chunk, out=str(Path(tmp) / "c.npz"))],
                           capture_output=True, text=True, timeout=600)
        if r.returncode == 0:
            t_dec, t_both, t_write, grown = (float(x) for x in r.stdout.split())
            chunk_bytes = chunk * n * 12
            print(f"GOAL chunked decode to a file keeps memory bounded: peak grew {grown / 1e6:.0f} MB = "
                  f"{grown / chunk_bytes:.1f} chunks of {chunk} frames for a {out_bytes / 1e9:.2f} GB output "
                  f"({'met' if grown < 6 * chunk_bytes + 64e6 else 'NOT met'}); decode {t_dec:.2f} s, decode + "
                  f"write {t_both:.2f} s vs decode {t_dec:.2f} s + writing alone {t_write:.2f} s "
                  f"({'overlapped' if t_both < t_dec + t_write else 'NOT overlapped'})")
            record("decode", f"chunked decode to .npz: peak memory growth ({out_bytes / 1e9:.2f} GB output)",
                   grown / 1e6, "MB", goal=f"< {(6 * chunk_bytes + 64e6) / 1e6:.0f}",
                   detail=f"{grown / chunk_bytes:.1f} chunks of {chunk} frames", group="memory")
            record("decode", "chunked decode + write vs decode + writing alone", t_both / (t_dec + t_write),
                   "× the sum", goal="< 1", detail=f"{t_both:.2f} s vs {t_dec:.2f} s + {t_write:.2f} s",
                   group="memory", fmt=".2f")
            fig.update(chunked_peak_bytes=grown, chunked_decode_s=t_dec, chunked_write_s=t_both)
        else:
            print(f"chunked decode failed: {r.stderr[-300:]}")

    # deform on the default model
    dm = load_model()
    allf = {f: float(v) for f, v in zip(range(3, 69), st.values[0, 2:])}
    dm.deform(allf)
    samples = [best(lambda: dm.deform(allf), 1) for _ in range(200)]
    t_def, t_def_min = float(np.median(samples)), float(np.min(samples))
    pts = sum(len(c.neutral) for c in dm.coords)
    print(f"GOAL deform, all 66 FAPs, default model ({pts} vertices, {len(dm.transforms)} Transforms) < 1 ms: median "
          f"{t_def * 1e3:.3f} ms, best {t_def_min * 1e3:.3f} ms ({'met' if t_def < 1e-3 else 'NOT met'})")
    record("decode", f"deform, all 66 FAPs, default model ({pts} vertices, {len(dm.transforms)} Transforms)",
           t_def * 1e3, "ms", goal="< 1", detail=f"median of 200; best {t_def_min * 1e3:.3f} ms", group="deform",
           summary=True, fmt=".3f")
    fig.update(deform_median_s=t_def, deform_best_s=t_def_min)

    # the reference decoder on a frame subset
    sub = np.arange(args.ref_frames)
    t0 = time.perf_counter()
    ref = reference_decode(scene, _slice(st, sub), unmasked="hold")
    t_ref = (time.perf_counter() - t0) / len(sub)
    got = decode(model, _slice(st, sub), range_check="lenient").meshes[0].points.astype(np.float64)
    rel = float(np.max(np.abs(got - ref[0]) / np.maximum(1.0, np.abs(ref[0]))))
    per_frame = times["auto"] / args.frames
    print(f"reference: {t_ref:.3f} s/frame vs {per_frame * 1e3:.3f} ms/frame -> {t_ref / per_frame:.0f} x "
          f"(target >= 200); max relative diff {rel:.2e} (target 1e-5)")
    record("decode", f"plain-loop reference decoder, {len(sub)} frames: decode speed-up", t_ref / per_frame, "×",
           goal=">= 200", detail=f"{t_ref:.3f} s/frame vs {per_frame * 1e3:.3f} ms/frame", group="reference")
    record("decode", "largest relative difference from the reference decoder", rel, "", goal="<= 1e-5",
           group="reference", fmt=".1e")
    if kernel.available():
        kd = plan_for(model).kernel_data(0)
        print(f"kernel: variants {', '.join(kernel.variants())}; tiles {kd.tiles[0]} vertices x {kd.tiles[1]} "
              f"blocks (from L2 {cache_sizes()['L2'] // 1024} KiB); {kernel.threads()} threads")
    print(f"load average after: {load_average()} (above the core count: other work shared the CPUs)")
    fig["load_after"] = load_average()
    if args.json:
        Path(args.json).write_text(json.dumps(fig, indent=1, default=float) + "\n")


def _slice(st: FapStream, rows: np.ndarray) -> FapStream:
    return FapStream(fps=st.fps, frame_numbers=st.frame_numbers[rows], mask=st.mask[rows], values=st.values[rows],
                     viseme=st.viseme[rows], expression=st.expression[rows], source=st.source)


if __name__ == "__main__":
    main()
