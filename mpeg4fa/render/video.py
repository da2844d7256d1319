"""PNG frames, H.264 MP4 (audio muxed in sync) and side-by-side comparisons; a media probe for checks.

Video: raw RGB frames are piped to the bundled ffmpeg (``imageio_ffmpeg.get_ffmpeg_exe()``) running in a
child process, fed by a writer thread, so rendering (this process) and encoding (ffmpeg) overlap.  The
output has ``round(duration × fps)`` frames, the first showing t = 0, where duration is the stream's
(one frame past its last frame number, D6); an audio track is padded with silence or cut to that duration.
"""

from __future__ import annotations

import os
import queue
import re
import subprocess
import tempfile
import threading
from collections.abc import Callable, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_path
from ..animate.animation import Animation
from ..errors import ExportError, MissingDependencyError
from .renderer import Renderer, draw_text_block

Progress = Callable[[int, int], None]


def ffmpeg_exe() -> str:
    """Path of the ffmpeg executable bundled with imageio-ffmpeg."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise MissingDependencyError(f"video output needs imageio-ffmpeg ({exc}): "
                                     "pip install 'mpeg4fa[render]'") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def _check_path(path: str | os.PathLike, suffixes: tuple[str, ...]) -> Path:
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise ExportError(f"{p}: expected a file name ending in {' or '.join(suffixes)}")
    return p


def write_png(img: np.ndarray, path: str | os.PathLike) -> None:
    """Write an (H, W, 3) uint8 image as PNG, atomically."""
    import imageio.v3 as iio

    p = _check_path(path, (".png",))
    with atomic_path(p) as tmp:
        iio.imwrite(tmp, np.ascontiguousarray(img), extension=".png")


class FfmpegWriter:
    """H.264 MP4 writer: frames go through a bounded queue to a thread that feeds ffmpeg's stdin.

    width, height: pixels (even, as yuv420p needs); fps: frames per second; audio: optional audio file muxed
    as AAC, padded/cut to ``duration`` seconds (required with audio).  ``write(img)`` takes (H, W, 3) uint8;
    ``close()`` waits for ffmpeg and raises :class:`ExportError` with ffmpeg's message on failure.
    """

    def __init__(self, path: str | os.PathLike, width: int, height: int, fps: float, *,
                 audio: str | os.PathLike | None = None, duration: float | None = None, crf: int = 18,
                 preset: str = "veryfast") -> None:
        if width % 2 or height % 2:
            raise ValueError(f"H.264 (yuv420p) needs even frame sizes, not {width}x{height}")
        self.width, self.height = width, height
        rate = Fraction(fps).limit_denominator(1001)
        cmd = [ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-nostdin", "-y",
               "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-r", str(rate), "-i", "pipe:0"]
        if audio is not None:
            cmd += ["-i", os.fspath(audio)]
        cmd += ["-map", "0:v:0", "-c:v", "libx264", "-preset", preset, "-crf", str(crf), "-pix_fmt", "yuv420p",
                "-r", str(rate)]
        if audio is not None:
            if duration is None:
                raise ValueError("audio needs the duration to pad or cut it to")
            cmd += ["-map", "1:a:0", "-c:a", "aac", "-b:a", "160k", "-af", f"apad=whole_dur={duration:.6f}",
                    "-t", f"{duration:.6f}"]
        cmd += ["-movflags", "+faststart", "-f", "mp4", os.fspath(path)]
        self._err = tempfile.TemporaryFile()
        self._proc: subprocess.Popen[bytes] | None = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._err)
        self._queue: queue.Queue[bytes | None] = queue.Queue(maxsize=6)
        self._failure: BaseException | None = None
        self._thread = threading.Thread(target=self._feed, daemon=True)
        self._thread.start()
        self.n_written = 0

    def _feed(self) -> None:
        stdin = self._proc.stdin if self._proc is not None else None
        assert stdin is not None
        while True:
            item = self._queue.get()
            if item is None:
                break
            if self._failure is not None:
                continue
            try:
                stdin.write(item)
            except (BrokenPipeError, OSError) as exc:
                self._failure = exc
        try:
            stdin.close()
        except OSError:
            pass

    def write(self, img: np.ndarray) -> None:
        if img.shape != (self.height, self.width, 3) or img.dtype != np.uint8:
            raise ValueError(f"frame of shape {img.shape} {img.dtype}, expected ({self.height}, {self.width}, 3)"
                             " uint8")
        if self._failure is not None:
            self.close()
        self._queue.put(np.ascontiguousarray(img).tobytes())
        self.n_written += 1

    def _message(self) -> str:
        self._err.seek(0)
        text = self._err.read().decode("utf-8", "replace").strip()
        return text.splitlines()[-1] if text else "no message"

    def close(self) -> None:
        if self._proc is None:
            return
        self._queue.put(None)
        self._thread.join()
        rc = self._proc.wait()
        proc, self._proc = self._proc, None
        msg = self._message() if rc or self._failure else ""
        self._err.close()
        if rc != 0 or self._failure is not None:
            raise ExportError(f"ffmpeg failed (exit status {proc.returncode}): {msg}")

    def abort(self) -> None:
        """Stop ffmpeg without waiting for it to finish the file."""
        if self._proc is None:
            return
        self._proc.kill()
        self._failure = self._failure or RuntimeError("aborted")
        self._queue.put(None)
        self._thread.join()
        self._proc.wait()
        self._proc = None
        self._err.close()


def _even(n: int) -> int:
    return n + (n % 2)


def _check_audio(audio: str | os.PathLike | None) -> Path | None:
    if audio is None:
        return None
    p = Path(audio)
    if not p.is_file():
        raise ExportError(f"{p}: audio file not found")
    return p


def render_png(animation: Animation, path: str | os.PathLike, frame: int = 0, *, size: int = 512,
               view: str = "front", aa: bool | str = True, overlay: bool = False, stream: Any = None) -> np.ndarray:
    """Render decoded frame ``frame`` (0-based index) to a PNG at ``path``; returns the (H, W, 3) image."""
    _check_path(path, (".png",))
    with Renderer(animation, size=size, view=view, aa=aa, overlay=overlay, stream=stream) as r:
        img = r.frame_index(frame)
    write_png(img, path)
    return img


def _output_times(duration: float, fps: float) -> np.ndarray:
    n = max(1, int(round(duration * fps)))
    return np.arange(n, dtype=np.float64) / fps


def _encode(path: Path, frames: Callable[[float], np.ndarray], times: np.ndarray, width: int, height: int,
            fps: float, audio: Path | None, duration: float, progress: Progress | None) -> int:
    with atomic_path(path) as tmp:
        writer = FfmpegWriter(tmp, width, height, fps, audio=audio, duration=duration)
        try:
            for k, t in enumerate(times):
                writer.write(frames(float(t)))
                if progress is not None:
                    progress(k + 1, len(times))
        except BaseException:
            writer.abort()
            raise
        writer.close()
    return len(times)


def render_video(animation: Animation, path: str | os.PathLike, *, audio: str | os.PathLike | None = None,
                 size: int = 512, view: str = "front", fps: float | None = None, progress: Progress | None = None,
                 aa: bool | str = False, overlay: bool = False, stream: Any = None) -> int:
    """Render an animation to an H.264 MP4 at ``path``; returns the number of video frames written.

    fps: output frame rate (default the animation's; another rate blends neighbouring frames).  audio: a
    sound file (WAV...) muxed as AAC, starting at t = 0 and padded/cut to the stream's duration.
    progress: called as ``progress(done, total)`` after each frame.  size must be even.
    """
    p = _check_path(path, (".mp4",))
    audio_p = _check_audio(audio)
    fps_out = float(fps or animation.fps)
    if not np.isfinite(fps_out) or fps_out <= 0:
        raise ValueError(f"fps must be finite and > 0, not {fps}")
    with Renderer(animation, size=size, view=view, aa=aa, overlay=overlay, stream=stream,
                  interpolate=abs(fps_out - animation.fps) > 1e-9) as r:
        times = _output_times(r.duration, fps_out)
        return _encode(p, r.frame, times, r.width, r.height, fps_out, audio_p, r.duration, progress)


def _label_panels(panels: list[np.ndarray], labels: Sequence[str] | None) -> np.ndarray:
    if labels:
        panels = [draw_text_block(img, [lab], corner="top-center") for img, lab in zip(panels, labels)]
    img = np.hstack(panels)
    h, w = img.shape[:2]
    if h % 2 or w % 2:
        img = np.pad(img, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
    return img


def render_compare(animations: Sequence[Animation], labels: Sequence[str] | None, path: str | os.PathLike, *,
                   frame: int | None = None, audio: str | os.PathLike | None = None, size: int = 512,
                   view: str = "front", fps: float | None = None, progress: Progress | None = None,
                   aa: bool | str = False, overlay: bool = False, streams: Sequence[Any] | None = None) -> int:
    """Render several animations side by side (left to right), each labelled at the top.

    A ``.png`` path renders decoded frame ``frame`` (default 0) of each; an ``.mp4`` path renders the longest
    duration at ``fps`` (default the first animation's), holding each shorter one on its last frame.
    Returns the number of frames written.
    """
    if not animations:
        raise ValueError("nothing to compare")
    if labels is not None and len(labels) != len(animations):
        raise ValueError(f"{len(labels)} labels for {len(animations)} animations")
    p = _check_path(path, (".png", ".mp4"))
    fps_out = float(fps or animations[0].fps)
    streams = list(streams) if streams is not None else [None] * len(animations)
    renderers: list[Renderer] = []
    try:
        for a, st in zip(animations, streams):
            renderers.append(Renderer(a, size=size, view=view, aa=aa if p.suffix.lower() == ".mp4" else True,
                                      overlay=overlay, stream=st, interpolate=abs(fps_out - a.fps) > 1e-9))
        if p.suffix.lower() == ".png":
            i = 0 if frame is None else frame
            img = _label_panels([r.frame_index(min(i, r.n_frames - 1)) for r in renderers], labels)
            write_png(img, p)
            return 1
        duration = max(r.duration for r in renderers)
        times = _output_times(duration, fps_out)
        first = _label_panels([r.frame(0.0) for r in renderers], labels)
        h, w = first.shape[:2]
        return _encode(p, lambda t: _label_panels([r.frame(t) for r in renderers], labels), times, w, h,
                       fps_out, _check_audio(audio), duration, progress)
    finally:
        for r in renderers:
            r.close()


_DURATION = re.compile(r"time=(\d+):(\d+):(\d+(?:\.\d+)?)")


def _null_run(path: Path, stream: str) -> str:
    proc = subprocess.run([ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", os.fspath(path), "-map", stream,
                           "-c", "copy", "-f", "null", "-"], capture_output=True, text=True, timeout=120)
    return proc.stderr


def probe_media(path: str | os.PathLike) -> dict[str, Any]:
    """Probe a video with the bundled ffmpeg: ``{"video_codec", "width", "height", "fps", "n_frames",
    "video_duration", "audio_codec" (or None), "audio_duration" (s, or None)}``."""
    p = Path(path)
    if not p.is_file():
        raise ExportError(f"{p}: no such file")
    info = _null_run(p, "0:v:0")
    m = re.search(r"Stream #0:\d+.*?: Video: (\w+).*?, (\d+)x(\d+)", info)
    if m is None:
        raise ExportError(f"{p}: no video stream found")
    fps_m = re.search(r"([\d.]+) fps", info)
    frames = re.findall(r"frame=\s*(\d+)", info)
    out: dict[str, Any] = {
        "video_codec": m.group(1), "width": int(m.group(2)), "height": int(m.group(3)),
        "fps": float(fps_m.group(1)) if fps_m else None, "n_frames": int(frames[-1]) if frames else 0,
        "video_duration": None, "audio_codec": None, "audio_duration": None,
    }
    if out["fps"]:
        out["video_duration"] = out["n_frames"] / out["fps"]
    a = re.search(r"Stream #0:\d+.*?: Audio: (\w+)", info)
    if a:
        out["audio_codec"] = a.group(1)
        at = _DURATION.findall(_null_run(p, "0:a:0"))
        out["audio_duration"] = _secs(at[-1]) if at else None
    return out


def _secs(hms: tuple[str, str, str]) -> float:
    return int(hms[0]) * 3600 + int(hms[1]) * 60 + float(hms[2])
