"""Live streaming (issue 26): latency from text to the first FAP frame, frame jitter with 50 concurrent
WebSocket clients on 127.0.0.1, the page's GLB and the basis error, for ``mpeg4fa serve`` on the default model.

Latency: a client sends ``say`` and times the first ``frame`` message (espeak-ng synthesis of the first sentence,
coarticulation, visual prosody, decoding and the morph weights happen in between).  Jitter: every client plays
the demo stream; a frame's deviation is its arrival minus (the client's median offset + the frame's time).
Goals: the first frame in < 0.5 s, jitter p99 < one frame (40 ms at 25 fps) with 50 clients
(frames due within the send lead of the start go out at once and are left out of the jitter).
Run: ``python benchmarks/live.py [--clients N] [--says N]``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py

import websockets  # noqa: E402

from _machine import cpu_model, load_average  # noqa: E402
from _record import record  # noqa: E402
from mpeg4fa.live.sources import FRAME_LEAD_S  # noqa: E402

LATENCY_GOAL_S, JITTER_GOAL_MS = 0.5, 40.0
SENTENCES = ["Good morning, how can I help you?", "Your parcel left the depot at nine.",
             "The weather will be sunny all week.", "Please hold the line for a moment.",
             "Thank you for calling, goodbye!"]


def demo_stream(repeat: int = 3):
    """The demo's built-in timings said ``repeat`` times (1.4 s each), with visual prosody."""
    from mpeg4fa.cli.demo_cmd import FALLBACK_TIMINGS
    from mpeg4fa.prosody import apply_prosody, from_timings
    from mpeg4fa.speech import lipsync, parse_timings

    rows = [line.split() for line in FALLBACK_TIMINGS.splitlines()]
    text = "".join(f"{ph} {float(a) + 1.4 * k:.2f} {float(b) + 1.4 * k:.2f}\n" for k in range(repeat)
                   for ph, a, b in rows)
    t = parse_timings(text, "<demo timings>")
    st = lipsync(t, fps=25.0)
    apply_prosody(st, from_timings(t), seed=0)
    return st


async def first_frame(url: str, text: str) -> float:
    async with websockets.connect(url, max_size=None) as ws:
        await ws.recv()
        t0 = time.perf_counter()
        await ws.send(json.dumps({"type": "say", "text": text}))
        while True:
            m = json.loads(await ws.recv())
            if m["type"] == "frame":
                return time.perf_counter() - t0
            if m["type"] == "error":
                raise RuntimeError(m["message"])


async def play_all(url: str, n: int) -> list[list[float]]:
    """n clients connect, then all play the served stream at once; per client the frames' deviations (ms)."""
    conns = [await websockets.connect(url, max_size=None) for _ in range(n)]
    for ws in conns:
        await ws.recv()

    async def one(ws) -> list[float]:
        await ws.send(json.dumps({"type": "play"}))
        out = []
        while True:
            m = json.loads(await ws.recv())
            if m["type"] == "frame" and m["t"] >= FRAME_LEAD_S:   # earlier frames go out at once
                out.append(time.perf_counter() - m["t"])
            elif m["type"] == "end":
                a = np.asarray(out)
                return list((a - np.median(a)) * 1000.0)
    try:
        return await asyncio.gather(*[one(ws) for ws in conns])
    finally:
        for ws in conns:
            await ws.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--says", type=int, default=5)
    args = ap.parse_args()
    from mpeg4fa.fap import write_fap
    from mpeg4fa.live import build_server

    print(f"CPU: {cpu_model()} ({os.cpu_count()} cores), load average {load_average()}")
    tmp = Path(tempfile.mkdtemp())
    st = demo_stream()
    write_fap(st, tmp / "demo.fap")
    t0 = time.perf_counter()
    server = build_server(None, [str(tmp / "demo.fap")])
    build = time.perf_counter() - t0
    face = server.face
    err_max, err_rms = face.error(st)
    print(f"face: {face.info()['targets_max']} morph targets at most per mesh ({', '.join(c['method'] for c in face.info()['coords'])}), "
          f"GLB {len(face.glb) / 1e6:.2f} MB, basis error on the demo stream max {err_max:.3f} mm, rms {err_rms:.4f} mm; "
          f"server built in {build:.2f} s")
    record("live", f"page GLB (default model, {face.info()['targets_max']} targets at most per mesh)",
           len(face.glb) / 1e6, "MB", detail=f"server built in {build:.2f} s", group="face")
    record("live", "basis error on the demo stream, largest per vertex", err_max, "mm",
           detail=f"RMS {err_rms:.4f} mm", group="face", fmt=".3f")
    loop = asyncio.new_event_loop()
    ready = threading.Event()

    def serve():
        asyncio.set_event_loop(loop)
        loop.run_until_complete(server.start("127.0.0.1", 0))
        ready.set()
        loop.run_forever()

    threading.Thread(target=serve, daemon=True).start()
    ready.wait(60)
    url = f"ws://127.0.0.1:{server.port}/ws"
    try:
        from mpeg4fa.speech.espeak import load_library

        load_library()
        lat = [asyncio.run(first_frame(url, SENTENCES[k % len(SENTENCES)])) for k in range(args.says)]
        med = float(np.median(lat))
        print(f"latency text -> first FAP frame: median {med * 1000:.0f} ms, max {max(lat) * 1000:.0f} ms over "
              f"{len(lat)} sentences (goal < {LATENCY_GOAL_S * 1000:.0f} ms: {LATENCY_GOAL_S / med:.1f}x under it)")
        record("live", "latency text -> first FAP frame (espeak-ng, coarticulation, prosody, decoding, weights)",
               med * 1000, "ms", goal=f"< {LATENCY_GOAL_S * 1000:.0f}",
               detail=f"median of {len(lat)} sentences, max {max(lat) * 1000:.0f} ms", group="speed", summary=True)
    except Exception as exc:  # espeak-ng missing: the latency is not measured
        print(f"latency: not measured ({exc})")

    t0 = time.perf_counter()
    res = asyncio.run(play_all(url, args.clients))
    wall = time.perf_counter() - t0
    dev = np.abs(np.concatenate(res))
    p50, p99, mx = (float(np.percentile(dev, p)) for p in (50, 99, 100))
    print(f"{args.clients} clients x {st.n_frames} frames ({st.duration:.2f} s at {st.fps:g} fps) in {wall:.2f} s: "
          f"frame jitter p50 {p50:.1f} ms, p99 {p99:.1f} ms, max {mx:.1f} ms (goal p99 < {JITTER_GOAL_MS:.0f} ms: "
          f"{JITTER_GOAL_MS / max(p99, 1e-3):.1f}x under it); server send lateness {server.stats.as_dict()}")
    record("live", f"frame jitter p99, {args.clients} clients playing a {st.duration:.1f} s stream at once", p99, "ms",
           goal=f"< {JITTER_GOAL_MS:.0f}", detail=f"p50 {p50:.1f} ms, max {mx:.1f} ms", group="speed", summary=True)
    late = server.stats.as_dict()
    if late.get("late_ms_p99") is not None:
        record("live", "server send lateness p99 (sent - scheduled), same run", late["late_ms_p99"], "ms",
               detail=f"p50 {late['late_ms_p50']:.1f} ms, max {late['late_ms_max']:.1f} ms", group="speed")
    asyncio.run_coroutine_threadsafe(server.close(), loop).result(30)
    loop.call_soon_threadsafe(loop.stop)


if __name__ == "__main__":
    main()
