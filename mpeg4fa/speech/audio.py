"""Speech audio in: WAV / FLAC / OGG / MP3 (and the other formats libsndfile reads) to mono float samples
at the rate a recogniser wants, with the checks the lip sync needs.

Reading uses :mod:`soundfile` (libsndfile, bundled in its wheel: WAV, FLAC, OGG/Vorbis/Opus, MP3); when
libsndfile cannot open a file (an MP3 variant it lacks, AAC/M4A...), the ffmpeg binary bundled by
``imageio-ffmpeg`` decodes it.  Channels are averaged; resampling is polyphase (``scipy.signal.resample_poly``).

Checks: an empty file, a file with no audio samples, an unreadable or unsupported sample format, and a
silent file (peak below −60 dBFS) are errors (:class:`~mpeg4fa.errors.ValidationError` /
:class:`~mpeg4fa.errors.ParseError` naming the file); clipping (≥ 0.1 % of the samples at full scale) and a
very low level (peak below −30 dBFS) are warnings (:class:`~mpeg4fa.errors.Diagnostic`) carried by the
:class:`Audio`; the library never prints.
"""

from __future__ import annotations

import os
import subprocess
from dataclasses import dataclass, field
from math import gcd
from pathlib import Path

import numpy as np

from ..errors import Diagnostic, LimitError, ParseError, ValidationError

AUDIO_SUFFIXES = (".wav", ".wave", ".flac", ".ogg", ".oga", ".opus", ".mp3", ".aif", ".aiff", ".au", ".m4a")
MAX_SECONDS = 4 * 3600.0
SILENT_DBFS = -60.0
QUIET_DBFS = -30.0
CLIP_SHARE = 0.001


@dataclass
class Audio:
    """Mono audio: ``samples`` (n,) float32 in [−1, 1] at ``sample_rate`` Hz, from ``source``; ``diagnostics``
    are the warnings found on reading (clipping, low level, channels mixed down, resampled)."""

    samples: np.ndarray
    sample_rate: int
    source: str = ""
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return self.samples.size / float(self.sample_rate)

    def pcm16(self) -> bytes:
        """The samples as little-endian int16 bytes (what pocketsphinx reads)."""
        return (np.clip(self.samples, -1, 1) * 32767).astype("<i2").tobytes()


def is_audio_path(path: str | os.PathLike) -> bool:
    """True when ``path`` has an audio suffix or starts with an audio container's magic bytes (RIFF/WAVE,
    fLaC, OggS, FORM/AIFF, an ID3 tag)."""
    p = Path(path)
    if p.suffix.lower() in AUDIO_SUFFIXES:
        return True
    try:
        with open(p, "rb") as f:
            head = f.read(12)
    except OSError:
        return False
    # (a bare MPEG frame sync is not sniffed: FF FE is also the UTF-16 byte-order mark of a TextGrid)
    return (head[:4] == b"RIFF" and head[8:12] in (b"WAVE", b"RF64")) or head[:4] in (b"fLaC", b"OggS") \
        or (head[:4] == b"FORM" and head[8:12] in (b"AIFF", b"AIFC")) or head[:3] == b"ID3"


def _ffmpeg_decode(path: str, rate: int) -> np.ndarray:
    try:
        import imageio_ffmpeg
    except ImportError:  # pragma: no cover - a required dependency
        raise ValidationError("cannot decode this audio file (libsndfile refused it and imageio-ffmpeg is "
                              "not installed)", source=path) from None
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    r = subprocess.run([exe, "-v", "error", "-nostdin", "-i", path, "-f", "s16le", "-acodec", "pcm_s16le",
                        "-ac", "1", "-ar", str(rate), "-"], capture_output=True, timeout=600)
    if r.returncode != 0:
        msg = r.stderr.decode("utf-8", "replace").strip().splitlines()
        raise ValidationError(f"not a readable audio file ({msg[-1] if msg else 'ffmpeg failed'})", source=path)
    return np.frombuffer(r.stdout, "<i2").astype(np.float32) / 32768.0


def resample(x: np.ndarray, rate: int, target: int) -> np.ndarray:
    """(n,) float -> (≈ n × target / rate,) float32 by polyphase filtering."""
    if rate == target:
        return np.asarray(x, np.float32)
    from scipy.signal import resample_poly

    g = gcd(int(rate), int(target))
    return resample_poly(np.asarray(x, np.float64), target // g, rate // g).astype(np.float32)


def read_audio(path: str | os.PathLike, rate: int | None = 16000) -> Audio:
    """Read ``path`` as mono float32, resampled to ``rate`` Hz (None: keep the file's rate).  See the
    module docstring for the errors and warnings."""
    src = str(path)
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise ValidationError(f"cannot read: {exc.strerror}", source=src) from None
    if size == 0:
        raise ValidationError("empty file (0 bytes): no audio", source=src)
    diags: list[Diagnostic] = []
    import soundfile as sf

    try:
        info = sf.info(src)
        if info.frames / max(1, info.samplerate) > MAX_SECONDS:
            raise LimitError(f"{info.frames / info.samplerate:.0f} s of audio; the limit is {MAX_SECONDS:.0f} s",
                             source=src)
        data, sr = sf.read(src, dtype="float32", always_2d=True)
        if data.shape[1] > 1:
            diags.append(Diagnostic(f"{data.shape[1]} channels mixed down to mono", src, code="audio-mono"))
        x = data.mean(axis=1)
    except LimitError:
        raise
    except (sf.LibsndfileError, RuntimeError, TypeError, ValueError) as exc:
        if p.suffix.lower() in (".wav", ".wave", ".flac", ".aif", ".aiff", ".au") and _has_magic(p):
            raise ParseError(f"unsupported or broken audio sample format ({exc})", source=src) from None
        x, sr = _ffmpeg_decode(src, rate or 16000), rate or 16000
    if x.size == 0:
        raise ValidationError("no audio samples in the file", source=src)
    if not np.isfinite(x).all():
        raise ValidationError("the audio holds non-finite samples (NaN/inf): wrong sample format?", source=src)
    peak = float(np.abs(x).max())
    if peak <= 10 ** (SILENT_DBFS / 20):
        raise ValidationError(f"the audio is silent (peak {20 * np.log10(max(peak, 1e-12)):.0f} dBFS)", source=src)
    clipped = float(np.mean(np.abs(x) >= 0.999))
    if clipped >= CLIP_SHARE:
        diags.append(Diagnostic(f"the audio is clipped ({100 * clipped:.2f} % of the samples at full scale): "
                                "loudness-based mouth opening saturates there", src, code="audio-clipped"))
    elif peak < 10 ** (QUIET_DBFS / 20):
        diags.append(Diagnostic(f"the audio is very quiet (peak {20 * np.log10(peak):.0f} dBFS): normalised",
                                src, code="audio-quiet"))
    if rate is not None and sr != rate:
        x = resample(x, int(sr), int(rate))
        sr = rate
    return Audio(np.asarray(x, np.float32), int(sr), src, diags)


def _has_magic(p: Path) -> bool:
    try:
        with open(p, "rb") as f:
            head = f.read(4)
    except OSError:
        return False
    return head in (b"RIFF", b"fLaC", b"FORM", b".snd", b"RIFX", b"RF64")
