"""FBA bitstream reader: :func:`read_fba` and :func:`iter_fba` -> :class:`~mpeg4fa.fap.FapStream`
(MPEG4-FBA.md §7, DECISIONS.md D15, D6, D10).

One output frame per plane (D6).  Every plane transmits the FAPs of the mask of the intra plane that
governs it, so ``mask`` rows repeat that mask; ``values`` are the dequantised values in FAP units (FAPU counts
or AU), ``viseme``/``expression`` the FAP 1/2 fields.  ``fps`` is the rate in force at the first plane (30
when none was sent, D15.7); frame numbers follow the skips (D15.8), and a time code sets the frame number
round(t·fps).  The stream has no name field: the FapStream is named ``mpeg4fa``, version ``2.1``.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO

import numpy as np

from .. import options as _options
from ..errors import Diagnostic, ValidationError
from ..fap import FapStream
from ..fap import checks as C
from . import _kernel
from .arith import adaptive, decode_segment
from .bits import BitReader, BitstreamError, BitstreamUnsupported, where
from .tables import (
    END_CODE, GROUPS, LEGACY_OBJECT_START, LEGACY_PLANE_START, LOW_FAPS, MARKERS, OBJECT_START, PLANE_START,
    QP, bound_from_m, decoded_fps, default_bounds, high_bound,
)

ALPHABET_DEFAULTS = _options.choices("alphabet_defaults")     # D15 (the table: mpeg4fa.options)
LEGACY_START_CODES = _options.choices("legacy_start_codes")
#: Bits made available at each plane start (a plane is far shorter; skip runs refill as they go).
PLANE_MARGIN = 1 << 15


@dataclass
class FbaInfo:
    """What ``mpeg4fa info`` prints about a bitstream: plane counts, quantisers, sizes and bit rate."""

    planes: int = 0
    intra_planes: int = 0
    fap_quants: list[int] = field(default_factory=list)
    bytes: int = 0
    duration: float = 0.0
    frame_rates: list[float] = field(default_factory=list)
    new_bounds_planes: int = 0
    time_codes: int = 0
    plane_start_codes: int = 0
    legacy_start_codes: int = 0
    suggested_gender: int | None = None

    @property
    def bit_rate(self) -> float:
        """bit/s over the stream's duration (frames × 1/fps); 0 for an empty stream."""
        return 8.0 * self.bytes / self.duration if self.duration > 0 else 0.0

    def as_dict(self) -> dict:
        return {"planes": self.planes, "intra_planes": self.intra_planes, "fap_quant": sorted(set(self.fap_quants)),
                "bytes": self.bytes, "duration_s": self.duration, "bit_rate_bps": self.bit_rate,
                "frame_rates": self.frame_rates, "new_bounds_planes": self.new_bounds_planes,
                "time_codes": self.time_codes, "plane_start_codes": self.plane_start_codes,
                "legacy_start_codes": self.legacy_start_codes}


def is_fba(data: bytes) -> bool:
    """True when ``data`` begins like an MPEG-4 bitstream: the start code prefix 0x000001 (an FBA object start
    code 0x000001BA, the legacy 0x00000101, or another start code, which :func:`read_fba` then refuses by
    name).  ASCII .fap text never begins with these bytes."""
    return len(data) >= 3 and data[:3] == b"\x00\x00\x01"


def _check_options(alphabet_defaults: str, legacy_start_codes: str, range_check: str) -> None:
    _options.check("alphabet_defaults", alphabet_defaults)
    _options.check("legacy_start_codes", legacy_start_codes)
    C.check_range_mode(range_check)


class _Decoder:
    """Plane-by-plane decoding state (§7.2–§7.7)."""

    def __init__(self, rd: BitReader, alphabet_defaults: str, legacy_start_codes: str,
                 use_kernel: bool = True) -> None:
        self.rd = rd
        self.src = rd.name
        self.once = alphabet_defaults == "once"
        self.refuse_legacy = legacy_start_codes == "refuse"
        self.warnings: list[Diagnostic] = []
        self.info = FbaInfo()
        self.fps: float | None = None          # FapStream rate (the first plane's)
        self.rate = 30.0                        # rate in force (D15.7)
        self.frame = -1
        self.time = 0.0
        self.fap_quant = 0
        self.mask = np.zeros(69, bool)
        self.low: list[int] = []
        self.bounds: tuple | None = None
        self.prev = [0] * 69
        self.vis = [0, 0, 0]
        self.exp = [0, 0, 0, 0]
        self.inter: dict[int, np.ndarray] = {}
        self.vis_inter: list = []
        self.exp_inter: list = []
        self.vflag = 0
        self.eflags = (0, 0)
        self.done = False
        self.kernel = _kernel.load() if use_kernel else None
        self._start()

    def warn(self, msg: str, bit: int) -> None:
        self.warnings.append(Diagnostic(msg, f"{self.src}:@{bit // 8}", None, None, "warning", "D15"))

    def error(self, msg: str, bit: int) -> BitstreamError:
        return BitstreamError(msg, self.src, bit)

    def _legacy(self, code: int, what: str, bit: int) -> None:
        self.info.legacy_start_codes += 1
        if self.refuse_legacy:
            raise self.error(f"legacy {what} start code 0x{code:08X} (refused: legacy_start_codes='refuse', "
                             f"D15.2)", bit)
        self.warn(f"legacy {what} start code 0x{code:08X} accepted (D15.2)", bit)

    def _start(self) -> None:
        rd = self.rd
        rd.ensure(64)
        if rd.available() < 32:
            if rd.available() == 0:
                raise self.error("empty stream: no FBA object start code 0x000001BA (D15.2)", 0)
            raise rd.truncated("the FBA object start code")
        code = rd.read(32)
        if code == LEGACY_OBJECT_START:
            self._legacy(code, "FBA object", 0)
        elif code != OBJECT_START:
            raise self.error(f"bad start code 0x{code:08X}; an FBA stream starts with 0x000001BA (D15.2)", 0)

    # ------------------------------------------------------------------------------------------ plane
    def plane(self) -> tuple | None:
        """Decode the next plane: (frame_number, mask (68,), values (68,), viseme (4,), expression (6,),
        bit offset) or None at the end code."""
        rd = self.rd
        rd.ensure(PLANE_MARGIN)
        at = rd.tell()
        peek = rd.peek_aligned32()
        if peek is None:
            raise self.error("missing end code 0x000001B1: the stream ends without it (truncated?; D15.2)",
                             rd.base + rd.nbits)
        elif peek == END_CODE:
            rd.align()
            rd.read(32)
            self._trailing()
            self.done = True
            return None
        elif peek in (PLANE_START, LEGACY_PLANE_START):
            rd.align()
            code_at = rd.tell()
            if peek == LEGACY_PLANE_START:
                self._legacy(peek, "plane", code_at)
            rd.read(32)
            self.info.plane_start_codes += 1
            at = rd.tell()
        elif peek >> 8 == 1:
            raise self.error(f"unexpected start code 0x{peek:08X} between planes (D15.2)",
                             rd.tell() + (-rd.tell() % 8))
        is_intra = rd.read(1, "a plane header")
        pm = rd.read(2, "a plane header")
        if pm == 0:
            raise self.error(f"plane {self.info.planes}: fba_paramset_mask is 0 (neither FAPs nor BAPs; "
                             f"{where(at + 1)}; D15.3)", at + 1)
        if pm & 2:
            raise BitstreamUnsupported(f"plane {self.info.planes}: BAP planes (fba_paramset_mask {pm}) are not "
                                       f"supported; mpeg4fa decodes face (FAP) planes only (D15.3)", self.src, at + 1)
        if not is_intra and self.bounds is None:
            raise self.error("the first plane is not an intra plane (no mask and quantiser in force; §7.3)", at)
        if is_intra:
            if rd.read(1, "a plane header"):
                fat = rd.tell()
                fr, sec, off = rd.read(8), rd.read(4), rd.read(1)
                rate = decoded_fps(fr, sec, off)
                if rate <= 0:
                    raise self.error(f"frame rate 0 (frame_rate {fr}, seconds {sec}; D15.7)", fat)
                if self.fps is not None and rate != self.rate:
                    self.warn(f"plane {self.info.planes}: the frame rate changes from {self.rate:g} to {rate:g} "
                              f"fps; the FapStream keeps {self.fps:g} fps and counts frames on (D15.7)", fat)
                self.rate = rate
                if rate not in self.info.frame_rates:
                    self.info.frame_rates.append(rate)
            if rd.read(1, "a plane header"):
                tat = rd.tell()
                h, m, mk, s = rd.read(5), rd.read(6), rd.read(1), rd.read(6)
                if not mk:
                    raise self.error("time code marker bit is 0 (§7.2)", tat + 11)
                self.info.time_codes += 1
                tc = 3600.0 * h + 60.0 * m + s
            else:
                tc = None
        else:
            tc = None
        skip = 0
        if rd.read(1, "a plane header"):
            while True:
                rd.ensure(64)
                chunk = rd.read(4, "number_of_frames_to_skip")
                skip += chunk
                if chunk != 15:
                    break
        if self.fps is None:
            self.fps = self.rate
        # D15.8 frame numbers and times
        if tc is not None:
            self.time = tc
            n = int(round(tc * self.fps))
            if n <= self.frame:
                raise self.error(f"plane {self.info.planes}: time code {tc:g} s does not follow frame "
                                 f"{self.frame} (D15.8)", at)
            self.frame = n
        else:
            self.frame += 1 + skip
            self.time += (1 + skip) / self.rate
        if is_intra:
            self._intra_header(at)
        self._segments(bool(is_intra))
        self.info.planes += 1
        vals = np.zeros(68, np.float32)
        for f in self.low:
            vals[f - 1] = self.prev[f]
        vis = (self.vis[0], self.vis[1], self.vis[2], self.vflag) if self.mask[1] else (0, 0, 0, 0)
        exp = (self.exp[0], self.exp[1], self.exp[2], self.exp[3]) + self.eflags if self.mask[2] else (0,) * 6
        return self.frame, self.mask[1:], vals, vis, exp, at

    def _intra_header(self, at: int) -> None:
        rd = self.rd
        fq = rd.read(5, "fap_quant")
        mask = np.zeros(69, bool)
        for gi, (first, last) in enumerate(GROUPS):
            mat = rd.tell()
            if not rd.read(1, "a mask"):
                raise self.error(f"FAP group {gi + 1}: marker bit is 0 (§7.3)", mat)
            mt = rd.read(2, "a mask")
            if mt == 3:
                mask[first:last + 1] = True
            elif mt in (1, 2):          # D15.5: types 1 and 2 alike
                n = last - first + 1
                bits = rd.read(n, "a mask")
                for k in range(n):
                    mask[first + k] = (bits >> (n - 1 - k)) & 1
        self.info.suggested_gender = rd.read(1, "suggested_gender")
        cat = rd.tell()
        if rd.read(1, "coding_type"):
            raise BitstreamUnsupported("coding_type 1 (DCT segment coding) is not supported: its syntax is not "
                                       "public (D15.4)", self.src, cat)
        flags = [rd.read(1, "the new min/max flags") for _ in range(4)]
        if self.bounds is None or not self.once:
            self.bounds = tuple(a.copy() for a in default_bounds(fq))
        imax, imin, pmax, pmin = self.bounds
        if any(flags):
            self.info.new_bounds_planes += 1
        for table, sign, flag in zip((imax, imin, pmax, pmin), (1, -1, 1, -1), flags):
            if not flag:
                continue
            for k, f in enumerate(LOW_FAPS):
                if MARKERS[k]:
                    mat = rd.tell()
                    if not rd.read(1, "the new min/max tables"):
                        raise self.error(f"new min/max tables: marker bit before FAP {f} is 0 (§7.6)", mat)
                if mask[f]:
                    table[f] = sign * bound_from_m(rd.read(5, "the new min/max tables"), fq)
        self.fap_quant = fq
        self.info.fap_quants.append(fq)
        self.info.intra_planes += 1
        self.mask = mask
        self.low = [f for f in LOW_FAPS if mask[f]]
        # inter models: rows of one table (shared with the compiled kernel), views per FAP
        ns = [int(pmax[f] - pmin[f] + 1) for f in self.low]
        width = max(ns) + 1 if ns else 1
        self.R = np.tile(np.arange(width, dtype=np.int64), (len(ns), 1))
        self.kn = np.array(ns, np.int64)
        self.kpmin = np.array([int(pmin[f]) for f in self.low], np.int64)
        self.kstep = np.array([int(QP[f]) * fq if fq else 1 for f in self.low], np.int64)
        self.inter = {f: self.R[j, :n + 1] for j, (f, n) in enumerate(zip(self.low, ns))}
        b = high_bound(fq)
        self.vis_inter = [adaptive(29), adaptive(29), adaptive(2 * b + 1)]
        self.exp_inter = [adaptive(13), adaptive(2 * b + 1), adaptive(13), adaptive(2 * b + 1)]

    def _segments(self, intra: bool) -> None:
        rd = self.rd
        fq = self.fap_quant
        hq = fq or 1
        b = high_bound(fq)
        mask = self.mask
        if mask[1]:
            at = rd.tell()
            syms: list[int] = []
            if intra:
                decode_segment(rd, [15, 15, b + 1], syms)
                v = [syms[0], syms[1], min(63, syms[2] * hq)]
            else:
                decode_segment(rd, self.vis_inter, syms)
                v = [self.vis[0] + syms[0] - 14, self.vis[1] + syms[1] - 14,
                     min(63, max(0, self.vis[2] + (syms[2] - b) * hq))]
            for j in (0, 1):
                if not 0 <= v[j] <= 14:
                    raise self.error(f"corrupt arithmetic data: viseme_select{j + 1} = {v[j]} is outside 0..14 "
                                     f"(D10)", at)
            self.vis = v
            self.vflag = rd.read(1, "viseme_def")
        if mask[2]:
            at = rd.tell()
            syms = []
            if intra:
                decode_segment(rd, [7, b + 1, 7, b + 1], syms)
                e = [syms[0], min(63, syms[1] * hq), syms[2], min(63, syms[3] * hq)]
            else:
                decode_segment(rd, self.exp_inter, syms)
                p = self.exp
                e = [p[0] + syms[0] - 6, min(63, max(0, p[1] + (syms[1] - b) * hq)), p[2] + syms[2] - 6,
                     min(63, max(0, p[3] + (syms[3] - b) * hq))]
            for j in (0, 2):
                if not 0 <= e[j] <= 6:
                    raise self.error(f"corrupt arithmetic data: expression_select{j // 2 + 1} = {e[j]} is "
                                     f"outside 0..6 (D10)", at)
            self.exp = e
            self.eflags = (rd.read(1, "init_face"), rd.read(1, "expression_def"))
        low = self.low
        if not low:
            return
        imax, imin, pmax, pmin = self.bounds  # type: ignore[misc]
        syms = []
        prev = self.prev
        if intra:
            decode_segment(rd, [int(imax[f] - imin[f] + 1) for f in low], syms)
            for f, s in zip(low, syms):
                prev[f] = (s + int(imin[f])) * (int(QP[f]) * fq if fq else 1)
        else:
            inter = self.inter
            models = [inter[f] for f in low]
            decode_segment(rd, models, syms)
            for f, s, m in zip(low, syms, models):
                inter[f] = m
                prev[f] += (s + int(pmin[f])) * (int(QP[f]) * fq if fq else 1)

    def fast(self, max_planes: int) -> list:
        """Inter planes decoded by the compiled kernel (low-level FAPs only), as plane rows; [] when the
        kernel is not built or does not apply here.  Stops before anything it does not handle."""
        if (self.kernel is None or self.bounds is None or self.mask[1] or self.mask[2] or not self.low
                or max_planes < 1):
            return []
        rd = self.rd
        rd.ensure(PLANE_MARGIN)
        max_planes = min(max_planes, 4096)
        nl = len(self.low)
        prev = np.array([self.prev[f] for f in self.low], np.int64)
        state = np.array([rd.pos], np.int64)
        vals = np.empty((max_planes, nl), np.int64)
        skip = np.empty(max_planes, np.int64)
        at = np.empty(max_planes, np.int64)
        p = ctypes.c_void_p
        k = int(self.kernel.mpeg4fa_fba_inter(
            rd.data, rd.nbits, p(state.ctypes.data), int(rd.eof), PLANE_MARGIN // 2, nl, p(self.R.ctypes.data),
            self.R.shape[1], p(self.kn.ctypes.data), p(self.kpmin.ctypes.data), p(self.kstep.ctypes.data),
            p(prev.ctypes.data), max_planes, p(vals.ctypes.data), p(skip.ctypes.data), p(at.ctypes.data)))
        if not k:
            return []
        rd.pos = int(state[0])
        for f, v in zip(self.low, prev.tolist()):
            self.prev[f] = v
        steps = 1 + skip[:k]
        frames = self.frame + np.cumsum(steps)
        self.frame = int(frames[-1])
        self.time += float(steps.sum()) / self.rate
        self.info.planes += k
        out = np.zeros((k, 68), np.float32)
        out[:, np.array(self.low) - 1] = vals[:k]
        m = self.mask[1:]
        z4, z6 = (0, 0, 0, 0), (0,) * 6
        return [(fr, m, row, z4, z6, a) for fr, row, a in zip(frames.tolist(), out, (at[:k] + rd.base).tolist())]

    def _trailing(self) -> None:
        rd = self.rd
        rd.ensure(PLANE_MARGIN)
        extra = rd.available()
        if extra >= 8:
            at = rd.tell()
            while not rd.eof:
                rd.pos = rd.nbits
                rd.ensure(PLANE_MARGIN)
            self.warn(f"{(rd.base + rd.nbits - at) // 8} byte(s) after the end code ignored", at)


def _block(dec: _Decoder, rows: list, range_check: str) -> FapStream:
    T = len(rows)
    fn = np.fromiter((r[0] for r in rows), np.int64, T)
    mask = np.array([r[1] for r in rows], bool).reshape(T, 68)
    vals = np.array([r[2] for r in rows], np.float32).reshape(T, 68)
    vis = np.array([r[3] for r in rows], np.int16).reshape(T, 4)
    exp = np.array([r[4] for r in rows], np.int16).reshape(T, 6)
    st = FapStream(fps=float(dec.fps or dec.rate), frame_numbers=fn, mask=mask, values=vals, viseme=vis,
                   expression=exp, source=dec.src, record_lines=np.zeros(T, np.int32))
    m = mask.copy()
    m[:, :2] = False
    err, warn = C.classify_range(vals.astype(np.float64), m, range_check)
    if err.any():
        i, c = (int(x) for x in np.argwhere(err)[0])
        msg = C.range_message(c + 1, float(vals[i, c]), range_check)[1]  # type: ignore[index]
        raise dec.error(f"plane at frame {int(fn[i])}: {msg}", rows[i][5])
    acc = C.RangeWarnings(dec.src)
    for c in np.flatnonzero(warn.any(axis=0)).tolist():
        r = np.flatnonzero(warn[:, c])
        i = int(r[0])
        msg = C.range_message(int(c) + 1, float(vals[i, c]), range_check)[1]  # type: ignore[index]
        acc.add(int(c) + 1, f"frame {int(fn[i])}: {msg}", None, None, int(fn[i]), count=int(r.size))
    for d in acc.flush():
        d.source = f"{dec.src}:@{rows[int(np.searchsorted(fn, d.extra['frame']))][5] // 8}"
        st.warnings.append(d)
    return st


def _source_name(obj) -> str:
    if isinstance(obj, (str, os.PathLike)):
        return os.fspath(obj)
    return str(getattr(obj, "name", "<bytes>"))


def _open(src: str | os.PathLike | bytes | IO[bytes]):
    if isinstance(src, (bytes, bytearray, memoryview)):
        return BitReader(bytes(src), "<bytes>"), None
    name = _source_name(src)
    if isinstance(src, (str, os.PathLike)):
        try:
            f = open(src, "rb")
        except OSError as exc:
            raise BitstreamError(f"cannot read: {exc.strerror or exc}", name, 0) from None
        return BitReader(f, name), f
    return BitReader(src, name), None


def iter_fba(src: str | os.PathLike | bytes | IO[bytes], chunk: int = 4096, *,
             alphabet_defaults: str = "per_intra", legacy_start_codes: str = "accept",
             range_check: str = "default", info: FbaInfo | None = None,
             kernel: bool = True) -> Iterator[FapStream]:
    """Decode an FBA bitstream as FapStream chunks of at most ``chunk`` planes, in bounded memory (the file
    is read in windows).  Options: ``alphabet_defaults`` (D15.6: ``"per_intra"`` | ``"once"``),
    ``legacy_start_codes`` (D15.2: ``"accept"`` with a warning | ``"refuse"``), ``range_check`` (D10).
    Errors: :class:`~mpeg4fa.fba.bits.BitstreamError` (a ParseError, ``file:@OFFSET``) and
    :class:`~mpeg4fa.fba.bits.BitstreamUnsupported` (DCT, BAP planes).  ``info``, when given, is filled in
    as the stream is read.  ``kernel``: use the compiled inter-plane kernel when it is built (same results).
    A stream without planes yields one empty chunk."""
    _check_options(alphabet_defaults, legacy_start_codes, range_check)
    if not isinstance(chunk, int) or chunk < 1:
        raise ValidationError(f"chunk must be an integer >= 1, not {chunk!r}")
    rd, own = _open(src)
    try:
        dec = _Decoder(rd, alphabet_defaults, legacy_start_codes, kernel)
        if info is not None:
            dec.info = info
        rows: list = []
        pending: FapStream | None = None
        while True:
            if dec.kernel is not None:
                rows.extend(dec.fast(chunk - len(rows)))
            r = None if len(rows) >= chunk else dec.plane()
            if r is None and len(rows) < chunk:
                break
            if r is not None:
                rows.append(r)
            if len(rows) >= chunk:
                blk = _block(dec, rows, range_check)
                blk.warnings[:0] = dec.warnings
                dec.warnings = []
                rows = []
                if pending is not None:
                    yield pending
                pending = blk
        dec.info.bytes = rd.total_bytes
        if rows or pending is None:
            blk = _block(dec, rows, range_check)
            if pending is not None:
                yield pending
            pending = blk
        pending.warnings = dec.warnings + pending.warnings
        if dec.info.planes:
            dec.info.duration = (dec.frame + 1) / pending.fps
        yield pending
    finally:
        if own is not None:
            own.close()


def read_fba(src: str | os.PathLike | bytes | IO[bytes], *, alphabet_defaults: str = "per_intra",
             legacy_start_codes: str = "accept", range_check: str = "default",
             info: FbaInfo | None = None, kernel: bool = True) -> FapStream:
    """Decode a whole FBA bitstream (a path, bytes or a binary file) into one FapStream; see
    :func:`iter_fba` for the options and errors.  ``stream.warnings`` holds the Diagnostics."""
    parts = list(iter_fba(src, 1 << 30, alphabet_defaults=alphabet_defaults,
                          legacy_start_codes=legacy_start_codes, range_check=range_check, info=info,
                          kernel=kernel))
    return parts[0] if len(parts) == 1 else FapStream.concatenate(parts)
