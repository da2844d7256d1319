"""What the live server streams: timelines of messages (audio chunks and FAP frames) from a file, from text
(espeak-ng + coarticulation + visual prosody), and channels fed by a receiver (PFAP RTP).

A timeline item is ``(t, lead, text)``: ``t`` the media time in seconds from the start of the request, ``lead``
how many seconds before ``t`` the message is sent (audio goes out earlier than the frames, so that the page
has it when the face needs it), ``text`` the JSON message without its request id (see :func:`with_id`).
"""

from __future__ import annotations

import asyncio
import base64
import json
import re
import threading
from dataclasses import dataclass, field
from typing import Any, AsyncIterator, Callable, Protocol

import numpy as np

from ..errors import ValidationError

#: seconds of sound per audio message; how early audio and frames are sent before their time.
AUDIO_CHUNK_S, AUDIO_LEAD_S, FRAME_LEAD_S = 0.2, 0.4, 0.1
#: most characters of one say request (the rest is refused: a page cannot queue an hour of speech).
MAX_TEXT = 20_000
_SENTENCE = re.compile(r"[^.!?;:\n]+(?:[.!?;:]+|\n+|$)")


def dumps(msg: dict[str, Any]) -> str:
    return json.dumps(msg, separators=(",", ":"))


def with_id(text: str, rid: int) -> str:
    """``text`` (a JSON object) with ``"id": rid`` put first."""
    return '{"id":%d,%s' % (rid, text[1:])


def split_sentences(text: str) -> list[str]:
    """Sentences (and clauses ended by ; :) of ``text``, stripped, the empty ones dropped."""
    return [s.strip() for s in _SENTENCE.findall(text) if s.strip() and re.search(r"\w", s)]


def audio_items(samples: np.ndarray, rate: int, t0: float) -> list[tuple[float, float, str]]:
    """``samples`` (n,) int16 cut into AUDIO_CHUNK_S messages ``{"type": "audio", "t", "rate", "pcm"}`` (pcm:
    base64 of little-endian int16) starting at media time ``t0``."""
    pcm = np.asarray(samples).astype("<i2")
    step = max(1, int(round(AUDIO_CHUNK_S * rate)))
    out = []
    for a in range(0, len(pcm), step):
        t = t0 + a / rate
        out.append((t, AUDIO_LEAD_S, dumps({"type": "audio", "t": round(t, 5), "rate": int(rate),
                                            "pcm": base64.b64encode(pcm[a:a + step].tobytes()).decode("ascii")})))
    return out


def frame_items(frames: list[dict[str, Any]]) -> list[tuple[float, float, str]]:
    return [(float(f["t"]), FRAME_LEAD_S, dumps(f)) for f in frames]


def merged(items: list[tuple[float, float, str]]) -> list[tuple[float, float, str]]:
    """Items in the order they are sent (t − lead)."""
    return sorted(items, key=lambda it: it[0] - it[1])


@dataclass
class FileTimeline:
    """A .fap/.fba stream (and optionally its WAV) decoded once; every play request replays it."""

    name: str
    duration: float
    fps: float
    items: list[tuple[float, float, str]]
    audio: bool
    n_frames: int

    @classmethod
    def load(cls, face: Any, path: str, audio: str | None = None) -> FileTimeline:
        from pathlib import Path

        from ..fba.streams import read_stream

        stream = read_stream(path)
        frames = face.frames(stream)
        items = frame_items(frames)
        duration = float(stream.duration)
        if audio is not None:
            from ..speech.audio import read_audio

            snd = read_audio(audio, rate=None)
            pcm = np.frombuffer(snd.pcm16(), "<i2")
            items += audio_items(pcm, snd.sample_rate, 0.0)
            duration = max(duration, snd.duration)
        return cls(Path(path).name, duration, float(stream.fps), merged(items), audio is not None, len(frames))

    async def timeline(self, clock: Callable[[], float]) -> AsyncIterator[tuple[float, float, str]]:
        yield 0.0, 1e9, dumps({"type": "start", "source": "file", "stream": self.name, "fps": self.fps,
                               "audio": self.audio, "duration": round(self.duration, 4)})
        for it in self.items:
            yield it
        yield self.duration, 0.0, dumps({"type": "end", "t": round(self.duration, 4), "frames": self.n_frames})


@dataclass
class Utterance:
    """One sentence spoken: its frames, int16 samples at ``rate``, duration (s)."""

    text: str
    frames: list[dict[str, Any]]
    samples: np.ndarray
    rate: int
    duration: float


class Speaker:
    """Text → utterances on one worker thread (espeak-ng keeps global state: one synthesis at a time).

    face: the :class:`~mpeg4fa.live.face.LiveFace`; fps: frame rate; prosody: add the visual-prosody layer
    (head nods, brows, blinks) with ``seed``."""

    def __init__(self, face: Any, fps: float = 25.0, prosody: bool = True, seed: int | None = 0) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.face, self.fps, self.prosody, self.seed = face, float(fps), prosody, seed
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mpeg4fa-say")

    def utter(self, text: str, lang: str = "en") -> Utterance:
        """Speak one sentence (blocking)."""
        from ..speech.say import say

        u = say(text, lang=lang, fps=self.fps)
        if self.prosody:
            from ..prosody import apply_prosody, utterance_prosody

            apply_prosody(u.stream, utterance_prosody(u, lang), None, self.seed)
        frames = self.face.frames(u.stream)
        rate = int(u.speech.sample_rate)
        duration = max(u.speech.duration, u.stream.duration)
        return Utterance(text, frames, np.asarray(u.speech.samples, np.int16), rate, duration)

    async def timeline(self, text: str, lang: str, clock: Callable[[], float]
                       ) -> AsyncIterator[tuple[float, float, str]]:
        """The messages of ``text``: start, then per sentence a ``sentence`` marker, its audio and frames
        (sentence k+1 is synthesised while k streams; a late one starts when it is ready), then end."""
        if len(text) > MAX_TEXT:
            raise ValidationError(f"text of {len(text)} characters (at most {MAX_TEXT})")
        sentences = split_sentences(text)
        if not sentences:
            raise ValidationError("nothing to say (no words in the text)")
        loop = asyncio.get_running_loop()
        fut = loop.run_in_executor(self.pool, self.utter, sentences[0], lang)
        offset, n = 0.0, 0
        try:
            for k in range(len(sentences)):
                utt = await fut
                if k + 1 < len(sentences):
                    fut = loop.run_in_executor(self.pool, self.utter, sentences[k + 1], lang)
                if k == 0:
                    yield 0.0, 1e9, dumps({"type": "start", "source": "text", "fps": self.fps, "audio": True,
                                           "rate": utt.rate, "sentences": len(sentences)})
                if k:                                   # a sentence synthesised late starts when ready
                    offset = max(offset, clock() + FRAME_LEAD_S)
                items = audio_items(utt.samples, utt.rate, offset)
                for f in utt.frames:
                    f["t"] = round(offset + f["t"], 4)
                items += frame_items(utt.frames)
                yield offset, AUDIO_LEAD_S, dumps({"type": "sentence", "k": k, "t": round(offset, 4),
                                                   "duration": round(utt.duration, 4), "text": utt.text})
                for it in merged(items):
                    yield it
                n += len(utt.frames)
                offset += utt.duration
        finally:
            if not fut.done():
                fut.cancel()
        yield offset, 0.0, dumps({"type": "end", "t": round(offset, 4), "frames": n})


class PieceSource(Protocol):
    """What a live channel reads (e.g. a PFAP RTP receiver): consecutive :class:`~mpeg4fa.fap.FapStream`
    pieces as they arrive, frame numbers increasing across pieces, at one frame rate; the iterator ends when
    the source does.  ``name`` is the channel's name in the page's ``subscribe`` message."""

    name: str

    def pieces(self) -> AsyncIterator[Any]: ...


@dataclass
class QueueSource:
    """A :class:`PieceSource` fed from any thread: ``put(piece)`` for each FapStream piece received,
    ``close()`` at the end (a receiver running in its own thread, e.g. ``mpeg4fa pfap recv --serve``)."""

    name: str = "pfap"
    _loop: asyncio.AbstractEventLoop | None = None
    _queue: asyncio.Queue | None = None
    _early: list = field(default_factory=list)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def put(self, piece: Any) -> None:
        with self._lock:
            if self._loop is None:
                self._early.append(piece)
                return
            assert self._queue is not None           # made with the loop (pieces())
            self._loop.call_soon_threadsafe(self._queue.put_nowait, piece)

    def close(self) -> None:
        self.put(None)

    async def pieces(self) -> AsyncIterator[Any]:
        with self._lock:
            self._loop = asyncio.get_running_loop()
            self._queue = asyncio.Queue()
            for p in self._early:
                self._queue.put_nowait(p)
            self._early.clear()
        while True:
            piece = await self._queue.get()
            if piece is None:
                return
            yield piece


class PfapSource:
    """A channel fed by a PFAP RTP receiver (``mpeg4fa.pfap.PfapReceiver``, docs/pfap.md): anything with
    ``fps`` and an async iterator ``aframes()`` of ``(t, frame)`` — ``frame.mask`` (68,) bool, ``.values``
    (68,) float32, ``.expression`` (6,) int16 as a FapStream row — in real time.  Each frame becomes a
    one-frame FapStream piece (frame number round(t × fps)); the receiver keeps the expression state across
    packet loss and runs the coarticulation, the server decodes and broadcasts."""

    def __init__(self, receiver: Any, name: str = "pfap") -> None:
        self.receiver, self.name = receiver, name

    async def pieces(self) -> AsyncIterator[Any]:
        from ..fap.stream import FapStream

        fps = float(self.receiver.fps)
        last = -1
        async for t, frame in self.receiver.aframes():
            n = max(int(round(float(t) * fps)), last + 1)
            last = n
            yield FapStream(fps=fps, frame_numbers=np.array([n], np.int64),
                            mask=np.asarray(frame.mask, bool).reshape(1, 68).copy(),
                            values=np.asarray(frame.values, np.float32).reshape(1, 68).copy(),
                            viseme=np.zeros((1, 4), np.int16),
                            expression=np.asarray(frame.expression, np.int16).reshape(1, 6).copy(),
                            source=getattr(getattr(self.receiver, "timeline", None), "source", "<pfap>"))
