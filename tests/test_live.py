"""Live streaming (issue 26): the page's face (FAP frames → morph weights), the server over real sockets on
127.0.0.1 (files, text, channels, bad requests, 50 concurrent clients with their frame jitter) and
``mpeg4fa serve`` through the installed entry point (clean shutdown on SIGTERM and --duration)."""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import websockets

from _support import optional
from mpeg4fa.fap import write_fap
from mpeg4fa.live import LiveFace, QueueSource, split_sentences
from mpeg4fa.live.sources import FRAME_LEAD_S
from test_web import demo_stream

MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))
#: frame jitter bound with 50 clients on the shared 2-core machine (ms, 99th percentile; docs/live.md)
JITTER_P99_MS = 60.0


def _espeak() -> None:
    from mpeg4fa.errors import MissingDependencyError
    from mpeg4fa.speech.espeak import load_library

    try:
        load_library()
    except MissingDependencyError as exc:
        optional("espeak", str(exc))


@pytest.fixture(scope="module")
def face():
    return LiveFace()


@pytest.fixture(scope="module")
def fap_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("live") / "demo.fap"
    write_fap(demo_stream(), p)
    return p


def _exact_local(coord, w):
    """Σ_j w_j · deltas_j of the decoder's own targets (independent of the live basis): (T, N, 3)."""
    out = np.zeros((w.shape[0],) + coord.neutral.shape)
    for j, tg in enumerate(coord.targets):
        out[:, tg.indices] += w[:, j, None, None] * np.asarray(tg.deltas, np.float64)[None]
    return out


def test_weights_reproduce_the_exact_form(face):
    """Page targets × frame weights = the decoder's exact displacements: to float32 rounding on the
    Coordinates the page keeps exactly, within the documented 0.25 mm (RMS 0.02 mm) where an SVD basis is
    used (64 targets, the web profile's limit)."""
    import mpeg4fa

    st = demo_stream()
    anim = mpeg4fa.decode(face.model, st)
    ws = face.weights(anim)
    assert face.info()["targets_max"] <= 64
    for lc, om in zip(face.coords, ws):
        dc = anim.coords[lc.coord]
        exact = _exact_local(dc, np.asarray(dc.weights, np.float64))[:, lc.union]
        page = (om.astype(np.float64) @ lc.basis).reshape(len(om), -1, 3)
        err = np.linalg.norm(page - exact, axis=2)
        if lc.method == "exact":
            assert err.max() < 1e-3 * max(1.0, np.abs(exact).max())
        else:
            assert err.max() < 0.25 and np.sqrt((err ** 2).mean()) < 0.02, (err.max(), np.sqrt((err ** 2).mean()))
    worst, rms = face.error(st)
    assert worst < 0.25 and rms < 0.02


def _piece(st, a, b, transmit=True):
    return type(st)(fps=st.fps, frame_numbers=st.frame_numbers[a:b], mask=st.mask[a:b] & transmit,
                    values=st.values[a:b], viseme=st.viseme[a:b], expression=st.expression[a:b])


def test_held_pieces_equal_one_decode(face):
    """Pieces decoded one after the other give the frames of the whole stream; a piece that transmits
    nothing holds the last values (D6 "hold"): its frames repeat the previous frame's weights."""
    st = demo_stream()
    whole = face.frames(st)
    held = face.held()
    parts = []
    for a, b in ((0, 7), (7, 8), (8, st.n_frames)):
        parts += face.frames(_piece(st, a, b), held=held)
    assert [f["t"] for f in parts] == [f["t"] for f in whole]
    for f, g in zip(parts, whole):
        np.testing.assert_allclose(np.concatenate(f["w"]), np.concatenate(g["w"]), atol=2e-4)
    held = face.held()
    first = face.frames(_piece(st, 0, 12), held=held)
    quiet = face.frames(_piece(st, 12, 20, transmit=False), held=held)
    for f in quiet:
        assert f["w"] == first[-1]["w"] and f["fap"] == []


def test_split_sentences():
    assert split_sentences("Hello there! How are you? Fine; thanks.\n\nBye") == [
        "Hello there!", "How are you?", "Fine;", "thanks.", "Bye"]
    assert split_sentences(" ... !! ") == []


# -- the server over real sockets -----------------------------------------------------------------------------
class Running:
    """A LiveServer running on its own event loop in a thread."""

    def __init__(self, server):
        self.server = server
        self.loop = asyncio.new_event_loop()
        started = threading.Event()

        def main():
            asyncio.set_event_loop(self.loop)
            self.loop.run_until_complete(server.start("127.0.0.1", 0))
            started.set()
            self.loop.run_forever()

        self.thread = threading.Thread(target=main, daemon=True)
        self.thread.start()
        assert started.wait(60)
        self.ws = f"ws://127.0.0.1:{server.port}/ws"

    def close(self):
        asyncio.run_coroutine_threadsafe(self.server.close(), self.loop).result(30)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(10)


@pytest.fixture(scope="module")
def running(face, fap_file):
    from mpeg4fa.live import FileTimeline, LiveServer, Speaker

    src = QueueSource("pfap")
    tl = FileTimeline.load(face, str(fap_file))
    server = LiveServer(face, streams={tl.name: tl}, speaker=Speaker(face), channels=[src],
                        responder=lambda q: "We open at nine." if "open" in q.lower() else "Sorry?")
    r = Running(server)
    r.source = src
    yield r
    r.close()


async def _collect(url, request, until="end", limit=60.0):
    """Messages after ``request`` up to ``until`` (arrival times in s from sending the request)."""
    out = []
    async with websockets.connect(url, max_size=None) as ws:
        hello = json.loads(await ws.recv())
        assert hello["type"] == "hello"
        t0 = time.perf_counter()
        await ws.send(json.dumps(request))
        while True:
            m = json.loads(await asyncio.wait_for(ws.recv(), limit))
            out.append((time.perf_counter() - t0, m))
            if m["type"] in (until, "error"):
                return hello, out


def test_http_serves_the_page(running):
    base = f"http://127.0.0.1:{running.server.port}"
    page = urllib.request.urlopen(base + "/").read().decode()
    assert "live.js" in page and "three.bundle.js" in page
    glb = urllib.request.urlopen(base + "/face.glb").read()
    assert glb[:4] == b"glTF" and len(glb) == len(running.server.face.glb)
    data = urllib.request.urlopen(base + "/live-data.js").read().decode()
    info = json.loads(data.split("=", 1)[1].rstrip().rstrip(";"))
    assert info["ws"] == "/ws" and info["streams"] == ["demo.fap"] and info["text"]
    for name in ("live.js", "player.css", "three.bundle.js"):
        assert urllib.request.urlopen(f"{base}/{name}").status == 200
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(base + "/../etc/passwd")
    assert e.value.code == 404


def test_file_stream_at_its_frame_rate(running):
    hello, msgs = asyncio.run(_collect(running.ws, {"type": "play"}))
    assert hello["streams"] == ["demo.fap"]
    frames = [(t, m) for t, m in msgs if m["type"] == "frame"]
    st = demo_stream()
    assert len(frames) == st.n_frames
    assert msgs[0][1]["type"] == "start" and msgs[-1][1]["type"] == "end"
    # frame k arrives at its time minus the lead (0.1 s): the last one about duration − 0.1 s after the first
    span = frames[-1][0] - frames[0][0]
    assert abs(span - (frames[-1][1]["t"] - frames[0][1]["t"])) < 0.15
    f = frames[10][1]
    assert len(f["w"]) == len(running.server.face.coords) and len(f["tr"]) == len(running.server.face.transforms)
    assert dict(map(tuple, f["fap"]))[3] == pytest.approx(float(st.values[10, 2]), abs=0.01)


def test_text_streams_audio_and_frames(running):
    _espeak()
    _, msgs = asyncio.run(_collect(running.ws, {"type": "say", "text": "Hello there. How are you?"}))
    kinds = [m["type"] for _, m in msgs]
    assert kinds[0] == "start" and kinds[-1] == "end" and kinds.count("sentence") == 2
    assert kinds.count("audio") > 5 and kinds.count("frame") > 25
    first = next(t for t, m in msgs if m["type"] == "frame")
    assert first < 3.0                                 # text -> first FAP frame (benchmarks/live.py measures it)
    frames = [m for _, m in msgs if m["type"] == "frame"]
    assert all(b["t"] > a["t"] for a, b in zip(frames, frames[1:]))
    audio = [m for _, m in msgs if m["type"] == "audio"]
    assert audio[0]["t"] == 0.0 and audio[0]["rate"] > 8000
    opening = np.array([dict(map(tuple, f["fap"])).get(3, 0.0) for f in frames])
    assert opening.max() > 50                         # the jaw opens while speaking


def test_ask_and_bad_requests(running):
    _espeak()
    _, msgs = asyncio.run(_collect(running.ws, {"type": "ask", "text": "When do you open?"}, until="sentence"))
    assert msgs[-1][1]["text"] == "We open at nine."

    async def bad():
        async with websockets.connect(running.ws) as ws:
            await ws.recv()
            replies = []
            for raw in ("not json", "[1]", json.dumps({"type": "nope"}), json.dumps({"type": "play", "stream": "x"}),
                        json.dumps({"type": "say", "text": 3}), json.dumps({"type": "say", "text": "..."}),
                        json.dumps({"type": "subscribe", "channel": "zz"})):
                await ws.send(raw)
                replies.append(json.loads(await asyncio.wait_for(ws.recv(), 10)))
            await ws.send(json.dumps({"type": "stats"}))
            replies.append(json.loads(await asyncio.wait_for(ws.recv(), 10)))
            return replies

    replies = asyncio.run(bad())
    assert [r["type"] for r in replies[:-1]] == ["error"] * 7
    assert replies[-1]["type"] == "stats" and replies[-1]["clients"] >= 1


def test_channel_broadcasts_pieces(running):
    """A receiver thread puts FapStream pieces into a QueueSource; every subscriber gets their frames."""
    st = demo_stream()

    async def sub(n):
        async with websockets.connect(running.ws) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "subscribe", "channel": "pfap"}))
            assert json.loads(await ws.recv())["type"] == "start"
            got = []
            while len(got) < n:
                got.append(json.loads(await asyncio.wait_for(ws.recv(), 20)))
            return got

    def feed():
        time.sleep(0.5)
        for a in range(0, st.n_frames, 5):
            b = min(st.n_frames, a + 5)
            running.source.put(type(st)(fps=st.fps, frame_numbers=st.frame_numbers[a:b], mask=st.mask[a:b],
                                        values=st.values[a:b], viseme=st.viseme[a:b], expression=st.expression[a:b]))

    async def both():
        threading.Thread(target=feed, daemon=True).start()
        return await asyncio.gather(sub(st.n_frames), sub(st.n_frames))

    a, b = asyncio.run(both())
    assert [m["i"] for m in a] == list(range(st.n_frames)) == [m["i"] for m in b]
    assert a[12]["w"] == b[12]["w"]


class _Receiver:
    """What PfapSource reads from a PFAP receiver: fps and aframes() -> (t, frame) in real time."""

    class Frame:
        def __init__(self, st, k):
            self.mask, self.values, self.expression = st.mask[k], st.values[k], st.expression[k]

    def __init__(self, st):
        self.st, self.fps = st, st.fps

    async def aframes(self):
        for k in range(self.st.n_frames):
            await asyncio.sleep(1 / self.fps)
            yield float(self.st.times[k]), self.Frame(self.st, k)


def _subscribe(url, channel, n):
    async def go():
        async with websockets.connect(url, max_size=None) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "subscribe", "channel": channel}))
            assert json.loads(await ws.recv())["type"] == "start"
            return [json.loads(await asyncio.wait_for(ws.recv(), 30)) for _ in range(n)]
    return asyncio.run(go())


def test_pfap_source_channel(face):
    """PfapSource turns a receiver's frames into pieces: the page gets the frames a file would give."""
    from mpeg4fa.live import LiveServer, PfapSource

    st = demo_stream()
    r = Running(LiveServer(face, channels=[PfapSource(_Receiver(st), "pfap")]))
    try:
        got = _subscribe(r.ws, "pfap", st.n_frames - 2)
    finally:
        r.close()
    whole = {f["i"]: f for f in face.frames(st)}
    assert got and all(g["w"] == whole[g["i"]]["w"] for g in got)


def test_real_pfap_receiver(face):
    """mpeg4fa.pfap's receiver behind PfapSource: packets sent over UDP reach the page as frames."""
    import mpeg4fa.pfap as pfap

    _espeak()
    from mpeg4fa.live import LiveServer, PfapSource

    rx = pfap.PfapReceiver("127.0.0.1", 0)
    r = Running(LiveServer(face, channels=[PfapSource(rx, "pfap")]))
    try:
        script = pfap.script_from_text("Hello there, how are you? :-)").script
        threading.Thread(target=lambda: (time.sleep(0.5), pfap.send_packets(pfap.packetize(script), rx.address)),
                         daemon=True).start()
        got = _subscribe(r.ws, "pfap", 30)
    finally:
        r.close()
        rx.close()
    assert len(got) == 30 and any(any(w != 0 for w in g["w"][0]) for g in got)   # the face moves


def test_pfap_recv_serve_end_to_end(tmp_path):
    """`mpeg4fa pfap recv --serve HOST:PORT` (the installed command): the page's WebSocket gets the frames of
    packets sent to the receiver's UDP port, and -o keeps what arrived."""
    import socket

    import mpeg4fa.pfap as pfap

    _espeak()

    def free(kind):
        s = socket.socket(socket.AF_INET, kind)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        return port

    udp, http = free(socket.SOCK_DGRAM), free(socket.SOCK_STREAM)
    out = tmp_path / "got.fap"
    cli = Path(sys.executable).with_name("mpeg4fa")
    proc = subprocess.Popen([str(cli), "pfap", "recv", "--port", str(udp), "--serve", f"127.0.0.1:{http}",
                             "--duration", "40", "-o", str(out), "-q"], stderr=subprocess.PIPE, text=True)
    try:
        url = f"ws://127.0.0.1:{http}/ws"
        deadline = time.time() + 30
        while True:                                   # the server's start-up (the face's GLB) takes a while
            try:
                socket.create_connection(("127.0.0.1", http), 0.5).close()
                break
            except OSError:
                assert time.time() < deadline and proc.poll() is None, proc.stderr.read() if proc.poll() else ""
                time.sleep(0.3)
        script = pfap.script_from_text("Hello there :-)").script
        threading.Thread(target=lambda: (time.sleep(0.5), pfap.send_packets(pfap.packetize(script),
                                                                           ("127.0.0.1", udp))),
                         daemon=True).start()
        got = _subscribe(url, "pfap", 20)
    finally:
        proc.terminate()
        err = proc.communicate(timeout=60)[1]
    assert len(got) == 20 and any(any(w != 0 for w in g["w"][0]) for g in got), err   # the face moves
    assert proc.returncode == 0 and out.is_file() and out.stat().st_size > 0, err


def test_fifty_clients_jitter(running):
    """50 clients connected at once play the file stream together; a frame's deviation is its arrival minus
    (the client's median offset + the frame's time): reported, and bounded here."""
    n = 50

    async def all_():
        conns = [await websockets.connect(running.ws, max_size=None) for _ in range(n)]
        try:
            for ws in conns:
                assert json.loads(await ws.recv())["type"] == "hello"

            async def one(ws):
                await ws.send(json.dumps({"type": "play"}))
                out = []
                while True:
                    m = json.loads(await asyncio.wait_for(ws.recv(), 60))
                    if m["type"] == "frame" and m["t"] >= FRAME_LEAD_S:      # earlier ones are due at once
                        out.append((time.perf_counter() - m["t"]) * 1000)
                    elif m["type"] == "end":
                        return out
            return await asyncio.gather(*[one(ws) for ws in conns])
        finally:
            for ws in conns:
                await ws.close()

    res = asyncio.run(all_())
    assert all(len(r) == demo_stream().n_frames - 3 for r in res)      # frames 0, 1, 2 are due at once
    dev = np.abs(np.concatenate([np.asarray(r) - np.median(r) for r in res]))
    p99 = float(np.percentile(dev, 99))
    print(f"50 clients: frame jitter p50 {np.percentile(dev, 50):.1f} ms, p99 {p99:.1f} ms")
    assert p99 < JITTER_P99_MS


# -- the command ------------------------------------------------------------------------------------------------
def _start(*args):
    p = subprocess.Popen([MPEG4FA, "serve", "--port", "0", *map(str, args)], stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    assert "serving the live player on http://127.0.0.1:" in line, line
    return p, int(line.split("http://127.0.0.1:")[1].split("/")[0])


def test_serve_command_sigterm(fap_file):
    p, port = _start(fap_file, "--no-text")
    try:
        hello, msgs = asyncio.run(_collect(f"ws://127.0.0.1:{port}/ws", {"type": "play", "stream": "demo.fap"}))
        assert not hello["text"] and sum(m["type"] == "frame" for _, m in msgs) == demo_stream().n_frames
        p.send_signal(signal.SIGTERM)
        assert p.wait(30) == 0
        assert "stopped:" in p.stderr.read()
    finally:
        p.kill() if p.poll() is None else None


def test_serve_command_duration_and_errors(tmp_path):
    r = subprocess.run([MPEG4FA, "serve", "--port", "0", "--duration", "0.5", "-q"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == ""
    bad = tmp_path / "bad.fap"
    bad.write_text("garbage\n")
    r = subprocess.run([MPEG4FA, "serve", "--port", "0", "--duration", "0.5", bad], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and r.stderr.startswith(f"{bad}:1:") and ": error: " in r.stderr.splitlines()[0]
    assert "Traceback" not in r.stderr
    r = subprocess.run([MPEG4FA, "serve", "--audio", str(bad)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--audio goes with a STREAM" in r.stderr
