"""PFAP over UDP: a real-time paced sender and the receiver (:class:`PfapReceiver`) that yields FAP frames.

The receiver is what ``mpeg4fa pfap recv`` and ``mpeg4fa serve`` use::

    rx = PfapReceiver(port=5004)                  # bound to 127.0.0.1 by default
    for t, frame in rx.frames(idle=1.0):          # live: frame n at arrival(first packet) + delay + n/fps
        ...                                       # frame: FapFrame (values (68,), mask, expression)
    async for t, frame in rx.aframes(idle=1.0):   # the same inside an asyncio loop
        ...
    rx.phoneme_events()                           # [PhonemeEvent]: phonemes with stress and F0, no audio
    rx.to_stream()                                # everything received, as a FapStream

Bad datagrams are counted in ``rx.stats`` and dropped; they never stop the receiver.
"""

from __future__ import annotations

import asyncio
import math
import select
import socket
import time
from collections.abc import AsyncIterator, Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from . import packet as P
from .packet import Packet

if TYPE_CHECKING:
    from ..fap.stream import FapStream
from .render import FapFrame, frame_of, render, to_stream
from .session import PhonemeEvent, Timeline, _signed32

#: default jitter buffer (s): frames are played this long after the first packet arrived
DEFAULT_DELAY = 0.2
#: default send lead (s): a packet goes out this long before its media time (the receiver's lookahead)
DEFAULT_LEAD = 0.3


def parse_address(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` -> (host, port); ValueError when malformed."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = default_host, text
    host = host.strip("[]") or default_host
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{text!r} is not HOST:PORT with a port 1..65535")
    return host, int(port)


@dataclass
class SendReport:
    """What :func:`send_packets` did: packets, bytes (RTP header + payload), media seconds, wall seconds,
    and the bit rate (RTP bits per media second)."""

    packets: int
    bytes: int
    media_s: float
    wall_s: float

    @property
    def bit_rate(self) -> float:
        return 8.0 * self.bytes / self.media_s if self.media_s > 0 else 0.0


def media_times(packets: list[Packet]) -> list[float]:
    """Media time (s) of each packet relative to the first one's timestamp."""
    if not packets:
        return []
    t0 = packets[0].header.timestamp
    return [_signed32(p.header.timestamp - t0) / P.CLOCK_RATE for p in packets]


def send_packets(packets: list[Packet], to: tuple[str, int], lead: float = DEFAULT_LEAD, realtime: bool = True,
                 media_s: float | None = None, sock: socket.socket | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 stop: Callable[[], bool] | None = None) -> SendReport:
    """Send ``packets`` to ``to`` over UDP, packet k at start + media time − ``lead`` (all at once when not
    ``realtime``).  ``media_s``: the content's length for the bit rate (default: the last packet's time)."""
    own = sock is None
    sock = sock or socket.socket(socket.AF_INET6 if ":" in to[0] else socket.AF_INET, socket.SOCK_DGRAM)
    times = media_times(packets)
    total = 0
    start = clock()
    try:
        for pkt, mt in zip(packets, times):
            if stop is not None and stop():
                break
            if realtime:
                wait = start + max(0.0, mt - lead) - clock()
                if wait > 0:
                    time.sleep(wait)
            data = P.encode(pkt)
            sock.sendto(data, to)
            total += len(data)
    finally:
        if own:
            sock.close()
    span = media_s if media_s is not None else (times[-1] if times else 0.0)
    return SendReport(len(packets), total, span, clock() - start)


class PfapReceiver:
    """A PFAP source on a UDP port that yields FAP frames (see module docstring).

    host/port: where to bind (port 0: any free port, see :attr:`address`); fps: frame rate of the frames;
    lang: phoneme-set language of the local coarticulation; delay: jitter buffer in s; payload_type: the
    dynamic RTP payload type to accept (None: any 96..127)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, fps: float = 25.0, lang: str = "en",
                 delay: float = DEFAULT_DELAY, payload_type: int | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        from ..speech.phonemes import load_phoneme_set

        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0, not {fps!r}")
        self.fps = float(fps)
        self.pset = load_phoneme_set(lang)
        self.delay = float(delay)
        self.clock = clock
        fam = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(fam, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.timeline = Timeline(payload_type, source=f"udp:{host}:{self.sock.getsockname()[1]}")
        self.first_arrival: float | None = None
        self.frames_out = 0
        self._block: tuple[int, int, int] | None = None    # (first frame, version, count)
        self._block_stream: FapStream | None = None
        self.on_packet: Callable[[Packet, float], None] | None = None

    @property
    def address(self) -> tuple[str, int]:
        h, p = self.sock.getsockname()[:2]
        return h, p

    @property
    def stats(self) -> dict[str, int]:
        d = dict(self.timeline.stats)
        d["lost"] = self.timeline.lost
        d["frames"] = self.frames_out
        return d

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> PfapReceiver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- input ---------------------------------------------------------------------------------------------
    def drain(self) -> int:
        """Read every datagram waiting (non-blocking); returns how many were added."""
        n = 0
        while True:
            try:
                data = self.sock.recv(P.MAX_PACKET_BYTES + 1)
            except (BlockingIOError, InterruptedError):
                return n
            except ConnectionRefusedError:      # an ICMP error of an earlier send on some platforms
                continue
            now = self.clock()
            pkt = self.timeline.feed(data, now)
            if pkt is not None:
                n += 1
                if self.first_arrival is None:
                    self.first_arrival = now
                if self.on_packet is not None:
                    self.on_packet(pkt, now)

    def poll(self, timeout: float) -> int:
        """Wait up to ``timeout`` s for datagrams, then read them all."""
        if timeout > 0:
            select.select([self.sock], [], [], timeout)
        return self.drain()

    def collect(self, duration: float | None = None, count: int | None = None, idle: float | None = None,
                stop: Callable[[], bool] | None = None) -> None:
        """Receive until ``duration`` s passed, ``count`` packets arrived, ``idle`` s went by without a
        packet (after the first), or ``stop()`` is true."""
        start = self.clock()
        while not self._done(start, duration, count, idle, stop):
            self.poll(0.05)

    def _done(self, start: float, duration, count, idle, stop) -> bool:
        now = self.clock()
        if duration is not None and now - start >= duration:
            return True
        if count is not None and self.timeline.stats["packets"] >= count:
            return True
        if stop is not None and stop():
            return True
        last = self.timeline.last_arrival
        return idle is not None and last is not None and now - last >= idle

    # -- output --------------------------------------------------------------------------------------------
    def phoneme_events(self) -> list[PhonemeEvent]:
        """The phonemes received so far (media time ms, duration, IPA, stress, F0): audio-free events."""
        return self.timeline.phonemes()

    def to_stream(self):
        """Everything received as one FapStream (frames from the earliest media time)."""
        return to_stream(self.timeline, self.fps, self.pset)

    def frame(self, n: int) -> FapFrame:
        """Frame ``n`` (media time n/fps) from what has arrived so far (cached in blocks of half a second)."""
        blk = self._block
        size = max(1, int(self.fps / 2))
        if blk is None or not blk[0] <= n < blk[0] + blk[2] or blk[1] != self.timeline.version:
            self._block_stream = render(self.timeline, self.fps, n, size, self.pset)
            self._block = (n, self.timeline.version, size)
            blk = self._block
        assert self._block_stream is not None    # rendered with the block above
        return frame_of(self._block_stream, n - blk[0])

    def _due(self) -> int | None:
        """The number of the frame due now (None before the first packet)."""
        if self.first_arrival is None:
            return None
        return int(math.floor((self.clock() - self.first_arrival - self.delay) * self.fps))

    def _finished(self, n: int, idle: float | None) -> bool:
        last = self.timeline.last_arrival
        return (idle is not None and last is not None and self.clock() - last >= idle
                and n / self.fps * 1000 >= self.timeline.end_ms())

    def _steps(self, duration: float | None, count: int | None, idle: float | None,
               stop: Callable[[], bool] | None, cap: float, drain: bool) -> Iterator[tuple[float, FapFrame] | float]:
        """The schedule :meth:`frames` and :meth:`aframes` follow: (t s, FapFrame) items when they are due, or
        a float, the seconds to wait (at most ``cap``) before the next look; ``drain``: read the socket first
        on each look (the async loop cannot block in :meth:`poll`)."""
        start = self.clock()
        n = 0
        while True:
            if drain:
                self.drain()
            due = self._due()
            if due is not None:
                while n <= due:
                    if n >= 0:
                        self.frames_out += 1
                        yield n / self.fps, self.frame(n)
                    n += 1
                if self._finished(n, idle):
                    return
            if self._done(start, duration, count, None, stop):
                return
            wait = cap if due is None or self.first_arrival is None else max(
                0.0, self.first_arrival + self.delay + n / self.fps - self.clock())
            yield min(wait, cap)

    def frames(self, duration: float | None = None, count: int | None = None, idle: float | None = None,
               stop: Callable[[], bool] | None = None) -> Iterator[tuple[float, FapFrame]]:
        """Live frames (t s, FapFrame) in real time until a stop condition (see :meth:`collect`; ``count``
        counts packets, ``idle`` also waits for the content's end)."""
        for step in self._steps(duration, count, idle, stop, 0.05, drain=False):
            if isinstance(step, tuple):
                yield step
            else:
                self.poll(step)

    async def aframes(self, duration: float | None = None, count: int | None = None, idle: float | None = None,
                      stop: Callable[[], bool] | None = None) -> AsyncIterator[tuple[float, FapFrame]]:
        """:meth:`frames` for an asyncio loop (the socket is read between frames, never blocking the loop)."""
        for step in self._steps(duration, count, idle, stop, 0.02, drain=True):
            if isinstance(step, tuple):
                yield step
            else:
                await asyncio.sleep(step)
