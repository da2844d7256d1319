"""Decoder speed (issue 5), printed as ratios measured in this one run.

Model: 10k vertices, one FaceDefTables for each of the 66 low-level FAPs, 4 intervals each, every table moving
the 10 % of vertices nearest a random centre (``mpeg4fa.testing.faces.synthetic_face``).  Stream: 10k frames,
all 66 FAPs transmitted in every frame.

* batch decode time (compiled kernel, and the numpy GEMM backend) vs this machine's roofline — the first decode
  of the process (fresh output pages) and the best of repeated decodes (pages recycled by the buffer pool): max(output bytes ÷ memory-copy bandwidth, table flops ÷
  float32 GEMM rate), both measured here; table flops = 2 × T × Σ_targets 3·K (the tables' non-zeros);
* speed-up over the plain-loop reference decoder (``mpeg4fa.animate.reference``) on a frame subset, and the
  largest difference between the two;
* single-frame ``FaceModel.deform`` time.

Usage: ``python benchmarks/decode.py [--frames 10000] [--vertices 10000]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa import decode  # noqa: E402
from mpeg4fa.animate import buffers, kernel  # noqa: E402
from mpeg4fa.animate.reference import reference_decode  # noqa: E402
from mpeg4fa.fap.stream import FapStream  # noqa: E402
from mpeg4fa.model import FaceModel  # noqa: E402
from mpeg4fa.testing.faces import synthetic_face  # noqa: E402


def best(fn, repeat: int = 3) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def copy_bandwidth() -> float:
    """Bytes per second of np.copyto between two pre-touched 256 MiB float32 buffers (best of 5)."""
    a = np.ones(64 * 1024 * 1024, np.float32)
    b = np.zeros_like(a)
    t = best(lambda: np.copyto(b, a), 5)
    return a.nbytes / t


def gemm_rate() -> float:
    """float32 GEMM flops per second (2048³, best of 3)."""
    n = 2048
    a = np.random.default_rng(0).random((n, n), dtype=np.float32)
    b = np.random.default_rng(1).random((n, n), dtype=np.float32)
    a @ b
    return 2.0 * n ** 3 / best(lambda: a @ b, 3)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--vertices", type=int, default=10_000)
    ap.add_argument("--ref-frames", type=int, default=2)
    args = ap.parse_args()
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
    t0 = time.perf_counter()
    backends = ["kernel", "numpy"] if kernel.available() else ["numpy"]
    for b in backends:   # compile the plan and each backend's layout (not timed below)
        decode(model, st.__class__.empty(2), range_check="lenient", backend=b)
    t_plan = time.perf_counter() - t0
    # the first decode of a process writes into fresh pages (the OS zeroes each one on first write); later
    # decodes of the same size write into pages the buffer pool (mpeg4fa.animate.buffers) recycled
    buffers.release()
    t0 = time.perf_counter()
    anim = decode(model, st, range_check="lenient")
    t_first = time.perf_counter() - t0
    # the machine is shared: measure bandwidth, GEMM rate and each decode three times, interleaved; keep the best
    bw, gemm = 0.0, 0.0
    times = {b: float("inf") for b in backends}
    for _ in range(3):
        bw, gemm = max(bw, copy_bandwidth()), max(gemm, gemm_rate())
        for b in backends:
            anim = None
            time.sleep(0.3)      # let BLAS worker threads (they spin after a GEMM) go idle before timing
            t0 = time.perf_counter()
            anim = decode(model, st, range_check="lenient", backend=b)
            times[b] = min(times[b], time.perf_counter() - t0)
            if os.environ.get("DECODE_BENCH_VERBOSE"):
                print(f"  {b}: {time.perf_counter() - t0:.3f} s", file=sys.stderr)
    roof = max(out_bytes / bw, table_flops / gemm)
    t_batch = times[backends[0]]
    plan = model._cache[("plan", "extrapolate", "fapu", "fapu")]
    blocks = plan.blocks(0)
    gemm_flops = 2.0 * args.frames * sum(d.shape[0] * d.shape[1] for _, _, _, d in blocks)
    got_k = anim.meshes[0].points                       # the last decode (numpy backend)
    # where the kernel's time goes: the same work into an output that is already paged in, and what a fresh
    # output of that size costs this machine by itself (np.empty + one write pass, vs the write pass alone)
    touched = fresh_fill = warm_fill = None
    if len(backends) > 1:
        from mpeg4fa.animate.decoder import _defaults, prepare

        amp, _ = prepare(model, st, _defaults(range_check="lenient"))
        kd = plan.kernel_data(0)
        buf = np.empty((args.frames, 3 * n), np.float32)
        kd.fill(buf, amp)
        touched = best(lambda: kd.fill(buf, amp), 3)
        del buf
        fresh_fill = best(lambda: np.empty((args.frames, 3 * n), np.float32).fill(1.0), 2)
        buf = np.empty((args.frames, 3 * n), np.float32)
        buf.fill(0.0)
        warm_fill = best(lambda: buf.fill(1.0), 2)
        del buf
    if len(backends) > 1:
        k_vs_np = float(np.max(np.abs(decode(model, _slice(st, np.arange(64)), range_check="lenient",
                                             backend="kernel").meshes[0].points - got_k[:64])))

    sub = np.arange(args.ref_frames)
    t0 = time.perf_counter()
    ref = reference_decode(scene, _slice(st, sub), unmasked="hold")
    t_ref = (time.perf_counter() - t0) / len(sub)
    got = decode(model, _slice(st, sub), range_check="lenient").meshes[0].points.astype(np.float64)
    diff = float(np.max(np.abs(got - ref[0])))
    rel = float(np.max(np.abs(got - ref[0]) / np.maximum(1.0, np.abs(ref[0]))))
    per_frame = t_batch / args.frames

    one = {3: 300.0}
    allf = {f: float(v) for f, v in zip(range(3, 69), st.values[0, 2:])}
    model.deform(allf)
    t_def1 = np.median([best(lambda: model.deform(one), 1) for _ in range(50)])
    t_def = np.median([best(lambda: model.deform(allf), 1) for _ in range(50)])
    t_def_min = best(lambda: model.deform(allf), 50)
    del anim

    print(f"model: {n} vertices, {len(ct)} targets (66 FAPs x 4 intervals), build {t_build:.2f} s, "
          f"plan {t_plan:.2f} s")
    print(f"machine: copy {bw / 1e9:.2f} GB/s, float32 GEMM {gemm / 1e9:.1f} GFLOP/s")
    print(f"stream: {args.frames} frames; output {out_bytes / 1e9:.2f} GB; table {table_flops / 1e9:.2f} GFLOP")
    print(f"roofline: max({out_bytes / bw:.3f} s memory, {table_flops / gemm:.3f} s flops) = {roof:.3f} s")
    roof_basis = max(out_bytes / bw, gemm_flops / gemm)
    print(f"first batch decode of the process (fresh pages, {backends[0]}): {t_first:.3f} s -> "
          f"{t_first / roof:.2f} x roofline")
    print(f"batch decode ({backends[0]}, pooled output pages): {t_batch:.3f} s  -> {t_batch / roof:.2f} x roofline "
          f"(target <= 2); "
          f"{out_bytes / t_batch / 1e9:.1f} GB/s of output, {table_flops / t_batch / 1e9:.0f} GFLOP/s of table "
          f"non-zeros ({kernel.threads()} threads)" if backends[0] == "kernel" else
          f"batch decode (numpy; kernel not built: {kernel.unavailable_reason()}): {t_batch:.3f} s  -> "
          f"{t_batch / roof:.2f} x roofline (target <= 2)")
    if touched is not None:
        print(f"  kernel into an output already paged in: {touched:.3f} s -> {touched / roof:.2f} x roofline; a fresh "
              f"{out_bytes / 1e9:.2f} GB array costs this machine {max(fresh_fill - warm_fill, 0):.3f} s of page "
              f"faults by itself (np.empty + fill {fresh_fill:.3f} s vs fill {warm_fill:.3f} s)")
    if len(backends) > 1:
        print(f"  numpy GEMM backend: {times['numpy']:.3f} s -> {times['numpy'] / roof:.2f} x roofline; the kernel "
              f"is {times['numpy'] / t_batch:.1f} x faster; max |kernel - numpy| {k_vs_np:.1e}")
    print(f"  the GEMM basis: {len(blocks)} column segments, GEMMs of {gemm_flops / 1e9:.1f} GFLOP "
          f"({gemm_flops / table_flops:.1f} x the tables' non-zeros) at {gemm_flops / times['numpy'] / 1e9:.0f} "
          f"GFLOP/s; vs the roofline of that basis ({roof_basis:.3f} s): {times['numpy'] / roof_basis:.2f} x")
    print(f"reference: {t_ref:.3f} s/frame vs {per_frame * 1e3:.3f} ms/frame -> {t_ref / per_frame:.0f} x "
          f"(target >= 200); max |diff| {diff:.2e} (relative {rel:.2e}; target 1e-5)")
    print(f"deform: all 66 FAPs median {t_def * 1e3:.3f} ms (best {t_def_min * 1e3:.3f}), one FAP "
          f"{t_def1 * 1e3:.3f} ms (target < 1 ms)")


def _slice(st: FapStream, rows: np.ndarray) -> FapStream:
    return FapStream(fps=st.fps, frame_numbers=st.frame_numbers[rows], mask=st.mask[rows], values=st.values[rows],
                     viseme=st.viseme[rows], expression=st.expression[rows], source=st.source)


if __name__ == "__main__":
    main()
