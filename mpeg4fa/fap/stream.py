"""``FapStream``: the in-memory form of a FAP stream (the contract between readers, decoder and lipsync)."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..errors import Diagnostic


@dataclass(eq=False)
class FapStream:
    """A sequence of FAP frames.

    Attributes (T = number of frames/records):
        fps: frame rate (frames per second, finite, > 0).
        frame_numbers: (T,) int64, strictly increasing; ``times = frame_numbers / fps`` (D6).
        mask: (T, 68) bool; column i is FAP i+1 (so FAP 1 is column 0, FAP 3 column 2).
        values: (T, 68) float32 low-level FAP values in FAP units (FAPU counts or AU); columns 0 and 1
            (FAP 1/2) are unused (0).  Values where ``mask`` is False are 0 and carry no meaning.
        viseme: (T, 4) int16: viseme_select1, viseme_select2, viseme_blend, viseme_def (FAP 1).
        expression: (T, 6) int16: select1, intensity1, select2, intensity2, init_face, expression_def (FAP 2).
        name, version: header fields (version "2.1" for streams made in code).
        source: file name for messages.
        record_lines: (T,) int32 line number of each record's value line (0 when made in code), so later
            stages (D11 warnings) can point into the file.
        warnings: positioned diagnostics the reader produced (header count mismatch, range warnings...).
    """

    fps: float
    frame_numbers: np.ndarray
    mask: np.ndarray
    values: np.ndarray
    viseme: np.ndarray
    expression: np.ndarray
    name: str = "mpeg4fa"
    version: str = "2.1"
    source: str = "<stream>"
    record_lines: np.ndarray | None = None
    warnings: list[Diagnostic] = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return int(self.frame_numbers.shape[0])

    def __len__(self) -> int:
        return self.n_frames

    @property
    def times(self) -> np.ndarray:
        """(T,) float64 seconds: frame_number / fps (D6)."""
        return self.frame_numbers.astype(np.float64) / float(self.fps)

    @property
    def duration(self) -> float:
        """Seconds from time 0 to one frame past the last frame."""
        if self.n_frames == 0:
            return 0.0
        return float((self.frame_numbers[-1] + 1) / self.fps)

    @classmethod
    def empty(cls, n_frames: int, fps: float = 25.0, **kw) -> FapStream:
        """A stream of ``n_frames`` records numbered 0..n-1 with nothing masked."""
        return cls(
            fps=float(fps), frame_numbers=np.arange(n_frames, dtype=np.int64),
            mask=np.zeros((n_frames, 68), bool), values=np.zeros((n_frames, 68), np.float32),
            viseme=np.zeros((n_frames, 4), np.int16), expression=np.zeros((n_frames, 6), np.int16), **kw)

    @classmethod
    def concatenate(cls, parts: list[FapStream]) -> FapStream:
        """One stream from consecutive pieces (e.g. the chunks of ``iter_fap``): header fields from the
        first, arrays and warnings joined in order.  Frame numbers must keep increasing (not re-checked)."""
        if not parts:
            raise ValueError("concatenate needs at least one FapStream")
        first = parts[0]

        def cat(name: str) -> np.ndarray:
            return np.concatenate([getattr(p, name) for p in parts])

        lines = None
        if all(p.record_lines is not None for p in parts):
            lines = np.concatenate([p.record_lines for p in parts])
        return cls(fps=first.fps, frame_numbers=cat("frame_numbers"), mask=cat("mask"), values=cat("values"),
                   viseme=cat("viseme"), expression=cat("expression"), name=first.name, version=first.version,
                   source=first.source, record_lines=lines, warnings=[w for p in parts for w in p.warnings])

    def rounded(self, decimals: int = 0) -> FapStream:
        """A copy with the low-level values rounded to ``decimals`` places (0: integers, as the standard's FAP
        values are and as Xface, Greta and the visage tools read them).  Generators (lipsync, say, prosody,
        demo) write their streams rounded; ``decimals=None`` on their commands keeps the exact floats."""
        if not isinstance(decimals, int) or isinstance(decimals, bool) or not 0 <= decimals <= 8:
            from ..errors import ValidationError

            raise ValidationError(f"decimals must be an integer 0..8, not {decimals!r}")
        out = copy.copy(self)
        out.values = np.round(np.asarray(self.values, np.float64), decimals).astype(np.float32)
        out.values[~np.asarray(self.mask, bool)] = 0
        out.warnings = list(self.warnings)
        return out

    def set_fap(self, fap_id: int, values: np.ndarray | float, frames: slice | np.ndarray | int = slice(None)) -> None:
        """Set low-level FAP ``fap_id`` (3..68) and its mask bit on ``frames``."""
        if not 3 <= fap_id <= 68:
            raise ValueError(f"set_fap takes FAP 3..68, not {fap_id}")
        self.values[frames, fap_id - 1] = values
        self.mask[frames, fap_id - 1] = True

    def equals(self, other: FapStream) -> bool:
        """Exact equality of all data (not warnings, source or record_lines)."""
        return (
            isinstance(other, FapStream) and self.fps == other.fps and self.name == other.name
            and self.version == other.version
            and np.array_equal(self.frame_numbers, other.frame_numbers)
            and np.array_equal(self.mask, other.mask)
            and np.array_equal(np.where(self.mask, self.values, 0), np.where(other.mask, other.values, 0))
            and np.array_equal(np.where(self.mask[:, :1], self.viseme, 0), np.where(other.mask[:, :1], other.viseme, 0))
            and np.array_equal(np.where(self.mask[:, 1:2], self.expression, 0),
                               np.where(other.mask[:, 1:2], other.expression, 0))
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FapStream) and self.equals(other)

    __hash__ = None  # type: ignore[assignment]
