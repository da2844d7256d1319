"""``mpeg4fa serve``: one asyncio server (the ``websockets`` library) on one port for the page (HTTP GET) and
the live stream (WebSocket at ``/ws``).  Protocol (JSON text messages; docs/live.md):

client → server: ``{"type": "say", "text", "lang"}``, ``{"type": "play", "stream"}``, ``{"type": "ask",
"text"}`` (the responder's answer is said), ``{"type": "subscribe", "channel"}``, ``{"type": "stop"}``,
``{"type": "stats"}``.  server → client: ``hello`` on connect, then per request (``id``) ``start``,
``sentence``, ``audio``, ``frame``, ``end``; ``error`` for a bad request; ``stats``.

Each client has at most one request streaming (a new one stops the old); channels (:class:`PieceSource`)
broadcast to their subscribers.  Messages are sent at ``start + t − lead`` (:mod:`.sources`).
"""

from __future__ import annotations

import asyncio
import json
import signal
import time
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Callable

import numpy as np

from .. import __version__
from ..errors import Mpeg4faError, ValidationError
from .sources import FRAME_LEAD_S, FileTimeline, PieceSource, Speaker, dumps, frame_items, with_id

#: the package files the page loads (mpeg4fa.web and its vendored three.js).
_PACKAGE_FILES = {"/player.css": ("mpeg4fa.web", "player.css"), "/live.js": ("mpeg4fa.web", "live.js"),
                  "/three.bundle.js": ("mpeg4fa.web._vendor", "three.bundle.js"),
                  "/LICENSE-three.txt": ("mpeg4fa.web._vendor", "LICENSE-three.txt")}
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8", ".css": "text/css",
          ".glb": "model/gltf-binary", ".json": "application/json", ".txt": "text/plain; charset=utf-8",
          ".png": "image/png", ".wav": "audio/wav"}


@dataclass
class Stats:
    """Send lateness (s) of the paced messages: actual send − scheduled, per message; clients served."""

    late: list[float] = field(default_factory=list)
    frames: int = 0
    clients: int = 0
    peak_clients: int = 0

    def as_dict(self) -> dict[str, Any]:
        a = np.asarray(self.late[-20000:]) * 1000.0

        def q(p: float) -> float | None:
            return round(float(np.percentile(a, p)), 3) if a.size else None

        return {"clients": self.clients, "peak_clients": self.peak_clients, "frames_sent": self.frames,
                "late_ms_p50": q(50), "late_ms_p99": q(99), "late_ms_max": q(100)}


def _page(title: str) -> str:
    import html

    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)}</title>
<link rel="icon" href="data:,">
<link rel="stylesheet" href="player.css">
</head>
<body>
<main id="app">
  <div id="view"><canvas id="face" aria-label="live face"></canvas></div>
  <form id="sayform" class="live-controls">
    <input id="text" type="text" aria-label="text to say" value="Hello! I am a talking head, live from mpeg4fa.">
    <button id="say" type="submit">Say</button>
    <select id="stream" aria-label="stream"></select>
    <button id="play" type="button">Play</button>
  </form>
  <p id="info"></p>
</main>
<script src="three.bundle.js"></script>
<script src="live-data.js"></script>
<script src="live.js"></script>
</body>
</html>
"""


class LiveServer:
    """The server: ``face`` (:class:`~mpeg4fa.live.face.LiveFace`), ``streams`` ({name: FileTimeline}),
    ``speaker`` (None: no text), ``channels`` (PieceSources), ``responder`` (question → answer text, for
    ``ask``), ``page`` (HTML of ``/``, default: the live player), ``files`` ({"/path": bytes} served too)."""

    def __init__(self, face: Any, *, streams: dict[str, FileTimeline] | None = None, speaker: Speaker | None = None,
                 channels: list[PieceSource] | None = None, responder: Callable[[str], str] | None = None,
                 page: str | None = None, files: dict[str, bytes] | None = None, title: str = "mpeg4fa live",
                 lang: str = "en") -> None:
        self.face, self.streams, self.speaker = face, dict(streams or {}), speaker
        self.channels = {c.name: c for c in channels or []}
        self.responder, self.lang = responder, lang
        self.files = dict(files or {})
        self.page = page or _page(title)
        self.stats = Stats()
        self.build_seconds = 0.0      # set by build_server: seconds to make the face's GLB and bases
        self._subs: dict[str, set] = {name: set() for name in self.channels}
        self._server: Any = None
        self.port: int | None = None
        self._data_js: bytes | None = None

    # -- HTTP ----------------------------------------------------------------------------------------------
    def _data(self) -> bytes:
        if self._data_js is None:
            info = dict(self.face.info(), version=__version__, streams=sorted(self.streams),
                        text=self.speaker is not None, channels=sorted(self.channels), lang=self.lang,
                        background=[0.80, 0.82, 0.85], glbFile="face.glb", ws="/ws")
            self._data_js = ("window.MPEG4FA_LIVE = " + json.dumps(info, separators=(",", ":")) + ";\n").encode()
        return self._data_js

    def _body(self, path: str) -> bytes | None:
        if path in ("/", "/index.html"):
            return self.page.encode("utf-8")
        if path in self.files:
            return self.files[path]
        if path == "/face.glb":
            return self.face.glb
        if path == "/live-data.js":
            return self._data()
        if path in _PACKAGE_FILES:
            pkg, name = _PACKAGE_FILES[path]
            try:
                return (resources.files(pkg) / name).read_bytes()
            except (OSError, ModuleNotFoundError):
                return None
        return None

    def _process_request(self, connection: Any, request: Any) -> Any:
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        path = request.path.split("?", 1)[0]
        if path == "/ws" and "websocket" in request.headers.get("Upgrade", "").lower():
            return None
        body = self._body(path)
        if body is None:
            return connection.respond(404, "not found\n")
        ext = path[path.rfind("."):] if "." in path.rsplit("/", 1)[-1] else ".html"
        headers = Headers([("Content-Type", _TYPES.get(ext, "application/octet-stream")),
                           ("Content-Length", str(len(body))), ("Cache-Control", "no-store"),
                           ("Connection", "close")])
        return Response(200, "OK", headers, body)

    # -- WebSocket -----------------------------------------------------------------------------------------
    async def _pace(self, ws: Any, rid: int, timeline: Any) -> None:
        """Send the timeline's items at base + t − lead (base: when the first item is ready)."""
        loop = asyncio.get_running_loop()
        base: float | None = None

        def clock() -> float:
            return 0.0 if base is None else loop.time() - base

        try:
            async for t, lead, text in timeline(clock):
                if base is None:
                    base = loop.time()
                due = base + t - lead
                now = loop.time()
                if due > now:
                    await asyncio.sleep(due - now)
                    self.stats.late.append(loop.time() - due)
                elif lead < 1e6 and t - lead > 0:
                    self.stats.late.append(now - due)
                await ws.send(with_id(text, rid))
                if text.startswith('{"type":"frame"'):
                    self.stats.frames += 1
        except Mpeg4faError as exc:
            await ws.send(dumps({"type": "error", "id": rid, "message": str(exc)}))

    async def _handler(self, ws: Any) -> None:
        from websockets.exceptions import ConnectionClosed

        self.stats.clients += 1
        self.stats.peak_clients = max(self.stats.peak_clients, self.stats.clients)
        task: asyncio.Task | None = None
        rid = 0
        try:
            await ws.send(dumps({"type": "hello", "version": __version__, "fps": self.face.fps,
                                 "streams": sorted(self.streams), "text": self.speaker is not None,
                                 "channels": sorted(self.channels), "ask": self.responder is not None}))
            async for raw in ws:
                try:
                    msg = json.loads(raw)
                    if not isinstance(msg, dict):
                        raise ValueError("not an object")
                except ValueError as exc:
                    await ws.send(dumps({"type": "error", "message": f"bad message: {exc}"}))
                    continue
                kind = msg.get("type")
                if kind == "stats":
                    await ws.send(dumps({"type": "stats", **self.stats.as_dict()}))
                    continue
                if kind in ("say", "ask", "play", "stop", "subscribe") and task is not None:
                    task.cancel()
                    task = None
                for subs in self._subs.values():
                    subs.discard(ws) if kind in ("say", "ask", "play", "stop", "subscribe") else None
                if kind == "stop":
                    continue
                rid += 1
                try:
                    timeline = self._timeline(kind, msg)
                except Mpeg4faError as exc:
                    await ws.send(dumps({"type": "error", "id": rid, "message": str(exc)}))
                    continue
                if kind == "subscribe":
                    self._subs[msg.get("channel", "")].add(ws)
                    await ws.send(dumps({"type": "start", "id": rid, "source": "channel",
                                         "channel": msg.get("channel"), "fps": self.face.fps, "audio": False}))
                    continue
                task = asyncio.create_task(self._pace(ws, rid, timeline))
        except ConnectionClosed:
            pass
        finally:
            if task is not None:
                task.cancel()
            for subs in self._subs.values():
                subs.discard(ws)
            self.stats.clients -= 1

    def _timeline(self, kind: Any, msg: dict) -> Any:
        if kind == "play":
            name = msg.get("stream") or (sorted(self.streams)[0] if self.streams else None)
            if name not in self.streams:
                raise ValidationError(f"no stream {name!r} (served: {', '.join(sorted(self.streams)) or 'none'})")
            return self.streams[name].timeline
        if kind in ("say", "ask"):
            if self.speaker is None:
                raise ValidationError("this server does not speak text (started with --no-text)")
            text = msg.get("text")
            if not isinstance(text, str):
                raise ValidationError("'text' must be a string")
            if kind == "ask":
                if self.responder is None:
                    raise ValidationError("this server has no answer table")
                text = self.responder(text)
            lang = msg.get("lang") or self.lang
            if not isinstance(lang, str):
                raise ValidationError("'lang' must be a string")
            return lambda clock: self.speaker.timeline(text, lang, clock)
        if kind == "subscribe":
            if msg.get("channel") not in self.channels:
                raise ValidationError(f"no channel {msg.get('channel')!r}")
            return None
        raise ValidationError(f"unknown message type {kind!r}")

    async def _channel(self, source: PieceSource) -> None:
        """Decode the source's pieces (held state, D6) and broadcast the frames at their time."""
        from websockets.asyncio.server import broadcast

        held = self.face.held()
        loop = asyncio.get_running_loop()
        base: float | None = None
        async for piece in source.pieces():
            frames = self.face.frames(piece, held=held)
            for t, lead, text in frame_items(frames):
                if base is None:
                    base = loop.time() - t
                due = base + t - lead
                if due > loop.time():
                    await asyncio.sleep(due - loop.time())
                subs = self._subs.get(source.name, set())
                broadcast(subs, with_id(text, 0))
                self.stats.frames += len(subs)

    # -- life ----------------------------------------------------------------------------------------------
    async def start(self, host: str = "127.0.0.1", port: int = 0) -> LiveServer:
        from websockets.asyncio.server import serve

        try:
            self._server = await serve(self._handler, host, port, process_request=self._process_request,
                                       max_size=1 << 16, ping_interval=20, compression=None)
        except OSError as exc:
            raise ValidationError(f"cannot listen: {exc.strerror or exc}", source=f"{host}:{port}") from None
        self.port = int(self._server.sockets[0].getsockname()[1])
        self.host = host
        self._tasks = [asyncio.create_task(self._channel(c)) for c in self.channels.values()]
        return self

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    async def close(self) -> None:
        for t in getattr(self, "_tasks", []):
            t.cancel()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
        if self.speaker is not None:
            self.speaker.pool.shutdown(wait=False, cancel_futures=True)

    async def run(self, host: str = "127.0.0.1", port: int = 0, duration: float | None = None,
                  ready: Callable[[LiveServer], None] | None = None, stop: asyncio.Event | None = None) -> None:
        """Serve until SIGINT/SIGTERM, ``duration`` seconds or ``stop`` is set; ``ready(server)`` once
        listening."""
        await self.start(host, port)
        stop = stop or asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, stop.set)
            except (NotImplementedError, RuntimeError):    # pragma: no cover - not the main thread
                pass
        if ready is not None:
            ready(self)
        try:
            if duration is None:
                await stop.wait()
            else:
                try:
                    await asyncio.wait_for(stop.wait(), duration)
                except asyncio.TimeoutError:
                    pass
        finally:
            await self.close()


def build_server(model: Any = None, streams: list[str] | None = None, audio: str | None = None, *,
                 text: bool = True, prosody: bool = True, seed: int | None = 0, max_targets: int = 64,
                 fps: float = 25.0, **kw: Any) -> LiveServer:
    """A :class:`LiveServer` for the files ``streams`` (``audio``: the WAV of the first), text (espeak-ng) unless
    ``text=False``, on ``model`` (default: the embedded default model).  Keywords go to LiveServer."""
    from .face import LiveFace

    t0 = time.perf_counter()
    face = LiveFace(model, max_targets=max_targets, fps=fps)
    timelines = {}
    for k, path in enumerate(streams or []):
        tl = FileTimeline.load(face, path, audio if k == 0 else None)
        timelines[tl.name] = tl
    speaker = Speaker(face, fps=fps, prosody=prosody, seed=seed) if text else None
    server = LiveServer(face, streams=timelines, speaker=speaker, **kw)
    server.build_seconds = time.perf_counter() - t0
    return server


__all__ = ["LiveServer", "Stats", "build_server", "FRAME_LEAD_S"]


def serve_receiver(rx: Any, host: str, port: int, *, duration: float | None = None, count: int | None = None,
                   idle: float | None = None, model: Any = None,
                   ready: Callable[[LiveServer], None] | None = None) -> None:
    """``mpeg4fa pfap recv --serve HOST:PORT``: the live player page on HOST:PORT showing what the PFAP receiver
    ``rx`` (:class:`mpeg4fa.pfap.PfapReceiver`) renders, as channel ``pfap``.  Stops on SIGINT/SIGTERM, after
    ``duration`` seconds, or when the receiver's frames end (``count`` frames, ``idle`` seconds without a
    packet); ``rx`` keeps everything it received."""
    from .sources import PfapSource

    class _Bounded:
        """``rx`` with recv's stop conditions; sets ``done`` when its frames end."""

        def __init__(self) -> None:
            self.fps = rx.fps
            self.timeline = getattr(rx, "timeline", None)
            self.done = asyncio.Event()

        async def aframes(self) -> Any:
            try:
                async for item in rx.aframes(count=count, idle=idle):
                    yield item
            finally:
                self.done.set()

    src = _Bounded()
    server = build_server(model, [], None, text=False, channels=[PfapSource(src, "pfap")])

    async def main() -> None:
        stop = asyncio.Event()
        if count is not None or idle is not None:
            async def watch() -> None:
                await src.done.wait()
                stop.set()

            asyncio.get_running_loop().create_task(watch())
        await server.run(host, port, duration, ready, stop)

    asyncio.run(main())
