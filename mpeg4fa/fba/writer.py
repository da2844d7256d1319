"""FBA bitstream writer: :func:`encode_fba` / :func:`write_fba` (MPEG4-FBA.md §7, DECISIONS.md D15.10).

Coding choices (what the decoder of :mod:`.reader` reads back exactly):

- every plane is a FAP plane; no plane start codes unless one is needed (below); the end code after 1-bit
  padding (§7.1);
- an intra plane first, then whenever the mask changes, every ``intra_every`` planes (default: one per second),
  and when a difference does not fit the inter alphabet; all other planes are predictive (closed loop: the
  prediction is the value the decoder reconstructs);
- each intra plane sends the frame rate (D15.7) and the skipped frame slots (D15.8); never a time code;
- the quantiser of §7.4 (level 0 if |v| <= step/2, else ⌊(|v| + step/2)/step⌋ with the sign restored), step
  QP[f]·quant (1 when quant = 0), blend/intensities with step quant; new intra bounds are sent when a level
  leaves the default alphabet (§7.6), levels beyond the largest bound (m = 31) are clamped to it; the inter
  max and min tables fitted to the governed planes' differences are sent each when it saves bits (exact cost
  of a fresh adaptive model, :meth:`_Encoder._fit_inter`); the default ``quant`` is ``DEFAULT_QUANT`` (16);
- FAP 2 in the decoder's order (never VIS-ENC's slot swap, D15.10).

Start-code emulation (D15.9).  The arithmetic coder stuffs a 1 after 22 zeros inside its segments.  Two
things can still upset the decoder and are checked on the bits as written: (a) the 14-bit read-ahead after a
segment meets 22 zeros counted across the segment's end (the decoder would remove a bit there and its fixed
rewind would land one bit off), and (b) the 32 bits at the byte boundary before a plane begin with the start
code prefix 0x000001.  Either is repaired by coding a plane again as an intra plane (first bit 1, models
reset): the plane after the segment, or the plane itself with slightly wider intra alphabets sent as new
bounds (other arithmetic codes).  Such repairs are rare and change nothing that the decoder outputs.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .. import options as _options
from .._io import atomic_open
from ..errors import Diagnostic, ValidationError
from ..fap import FapStream, write_fap
from ..fap.checks import check_values
from . import _kernel
from .arith import adaptive, encode_segment
from .tables import (
    DEFAULT_QUANT, END_CODE, GROUPS, LOW_FAPS, MARKERS, MAX_BOUND_M, OBJECT_START, QP, RANGE_DELTA, REWIND, ZERO_RUN,
    bound_from_m, decoded_fps, default_bounds, frame_rate_fields, high_bound, nearest_frame_rate_fields,
)

_LOW = np.array(LOW_FAPS, np.int64)
#: Variants tried for one plane before giving up on a repair.
MAX_VARIANTS = 12


def quantise(v: np.ndarray, step: np.ndarray | float) -> np.ndarray:
    """§7.4 encoder quantiser: 0 if |v| <= step/2, else ⌊(|v| + step/2)/step⌋ with the sign of v (int64)."""
    a = np.abs(v)
    half = np.asarray(step, np.float64) / 2.0
    lev = np.where(a <= half, 0.0, np.floor((a + half) / step))
    return (np.sign(v) * lev).astype(np.int64)


def _qscalar(v: float, step: int) -> int:
    a = abs(v)
    if a <= step / 2.0:
        return 0
    lev = int(math.floor((a + step / 2.0) / step))
    return lev if v > 0 else -lev


def _m_for(bound: int, fq: int) -> int:
    """Smallest m (5 bits) with m·60 // fq >= bound (31 at most)."""
    for m in range(MAX_BOUND_M + 1):
        if bound_from_m(m, fq) >= bound:
            return m
    return MAX_BOUND_M


@dataclass
class _PlaneRec:
    start: int            # bit position in the output where the plane (or its start code) begins
    intra: bool
    variant: int
    bounds: tuple | None  # the bound tables before the plane ("once" mode)


class _Encoder:
    def __init__(self, s: FapStream, quant: int, intra_every: int, alphabet_defaults: str,
                 kernel: bool = True) -> None:
        self.s = s
        self.kernel = _kernel.load() if kernel else None
        self.fq = quant
        self.every = intra_every
        self.once = alphabet_defaults == "once"
        self.fit = not self.once
        self.out = bytearray()
        self.warnings: list[Diagnostic] = []
        fps = float(s.fps)
        fields = frame_rate_fields(fps)
        if fields is None:
            fields = nearest_frame_rate_fields(fps)
            self.warnings.append(Diagnostic(
                f"fps {fps!r} cannot be coded exactly (frame_rate + seconds/16, × 1000/1001); written as "
                f"{decoded_fps(*fields)!r} (D15.7)", s.source, None, None, "warning", "D15"))
        self.rate_fields = fields
        self.fps = decoded_fps(*fields)
        self.mask = np.asarray(s.mask, bool)
        self.vals = np.asarray(s.values, np.float64)
        self.vis = np.asarray(s.viseme, np.int64)
        self.exp = np.asarray(s.expression, np.int64)
        self.fn = np.asarray(s.frame_numbers, np.int64)
        self.fnl: list[int] = self.fn.tolist()
        self.steps = np.array([int(QP[f]) * quant if quant else 1 for f in range(69)], np.int64)
        self.hb = high_bound(quant)
        self.hq = quant or 1
        self.bounds: tuple | None = None
        self.records: list[_PlaneRec] = []
        T = self.mask.shape[0]
        self.rec_vals = np.zeros((T, 68), np.float32)      # the reconstruction, plane by plane
        self.rec_vis = np.zeros((T, 4), np.int16)
        self.rec_exp = np.zeros((T, 6), np.int16)
        self.changed = np.ones(T, bool)                    # the mask differs from the previous frame's
        if T > 1:
            self.changed[1:] = (self.mask[1:] != self.mask[:-1]).any(axis=1)
        self.changedl: list[bool] = self.changed.tolist()
        self.symbuf = np.zeros(68, np.int64)
        self.segbuf = np.empty(64 * 68 + 64, np.uint8)
        self.zrbuf = np.zeros(1, np.int64)
        self.ptrs = (self.symbuf.ctypes.data, self.segbuf.ctypes.data, self.zrbuf.ctypes.data)
        self.pending: list[tuple[int, int, int, bool]] = []   # (plane, end, zeros, last segment)
        self.peeks: list[tuple[int, int]] = []                 # (plane, start)
        self.cur_mask: np.ndarray | None = None
        self.since_intra = 0
        self.low: np.ndarray = np.zeros(0, np.int64)
        self.prev = np.zeros(69, np.int64)
        self.pvis = [0, 0, 0]
        self.pexp = [0, 0, 0, 0]
        self.inter: list = []
        self.vis_inter: list = []
        self.exp_inter: list = []

    # ------------------------------------------------------------------------------------------ bits
    def put(self, value: int, n: int) -> None:
        """The n low bits of ``value``, MSB first (a fixed-length field: no stuffing)."""
        self.out += format(value, f"0{n}b").encode().translate(_TR)

    # ----------------------------------------------------------------------------------------- planes
    def run(self) -> None:
        self.put(OBJECT_START, 32)
        forced: dict[int, int] = {}       # plane -> variant (0 = forced intra)
        i = 0
        T = self.s.n_frames
        ended = False
        while True:
            if i < T:
                self._plane(i, forced.get(i))
                i += 1
            else:
                self.out.extend(b"\x01" * (-len(self.out) % 8))
                self.put(END_CODE, 32)
                ended = True
            bad = self._check(final=ended)
            if bad is None:
                if ended:
                    return
                continue
            k, variant = bad
            forced[k] = variant
            for j in list(forced):
                if j > k:
                    del forced[j]
            self._rewind_to(k)
            i = k
            ended = False

    def _rewind_to(self, k: int) -> None:
        rec = self.records[k]
        del self.out[rec.start:]
        del self.records[k:]
        self.pending = [p for p in self.pending if p[0] < k]
        self.peeks = [p for p in self.peeks if p[0] < k]
        self.bounds = rec.bounds
        # the mask in force before plane k: the plane k-1's (an intra plane is forced at k anyway)
        self.cur_mask = None

    def _check(self, final: bool) -> tuple[int, int] | None:
        """The first emulation problem whose bits are all written: (plane to code again as intra, variant)."""
        out = self.out
        n = len(out)
        keep = []
        bad = None
        for rec in self.pending:
            j, e, z, last = rec
            if e + REWIND - 1 > n and not final:
                keep.append(rec)
                continue
            lz = 0
            for b in out[e:e + REWIND - 1]:
                if b:
                    break
                lz += 1
            if bad is None and z + lz >= ZERO_RUN:
                bad = self._repair(j, last)
        self.pending = keep
        keepp = []
        for peek in self.peeks:
            j, s = peek
            a = s + (-s % 8)
            if a + 24 > n and not final:
                keepp.append(peek)
                continue
            if bad is None and bytes(out[a:a + 24]) == _PREFIX_BITS:
                bad = (j, self._next_variant(j))
        self.peeks = keepp
        return bad

    def _next_variant(self, j: int) -> int:
        rec = self.records[j]
        v = rec.variant + 1 if rec.intra else 0
        if v > MAX_VARIANTS or (v > 0 and not self._has_low(j)):
            raise ValidationError(f"frame {int(self.fn[j])}: cannot code this plane without start-code emulation "
                                  f"(D15.9); try another quant", self.s.source)
        return v

    def _has_low(self, j: int) -> bool:
        return bool(self.mask[j, 2:].any())

    def _repair(self, j: int, last: bool) -> tuple[int, int]:
        if last and j + 1 < len(self.records) and not self.records[j + 1].intra:
            return j + 1, 0
        return j, self._next_variant(j)

    def _plane(self, i: int, forced: int | None) -> None:
        m = self.mask[i]
        intra = (forced is not None or self.cur_mask is None or self.changedl[i]
                 or self.since_intra >= self.every)
        start = len(self.out)
        lev = None
        if not intra:
            lev = quantise(self.vals[i, self.lowcols] - self.prev[self.low], self.lowsteps)
            if lev.size and ((lev > self.pmax_low) | (lev < self.pmin_low)).any():
                intra = True
        snapshot = tuple(a.copy() for a in self.bounds) if (self.once and self.bounds is not None) else None
        self.records.append(_PlaneRec(start, intra, forced or 0, snapshot))
        if i:
            self.peeks.append((i, start))
        fnl = self.fnl
        skip = fnl[i] - (fnl[i - 1] + 1 if i else 0)
        if intra:
            # is_intra 1, paramset mask 01 (FAPs), is_frame_rate 1 + frame_rate/seconds/frequency_offset,
            # is_time_code 0
            fr, sec, off = self.rate_fields
            self.put((0b1011 << 14) | (fr << 6) | (sec << 2) | (off << 1), 18)
        else:
            self.put(0b001, 3)                       # is_intra 0, paramset mask 01
        if skip:
            self.put(1, 1)
            while skip >= 15:
                self.put(15, 4)
                skip -= 15
            self.put(skip, 4)
        else:
            self.put(0, 1)
        if intra:
            self._intra(i, m, forced or 0)
            self.since_intra = 1
        else:
            assert lev is not None                   # quantised above for every inter plane
            self._inter(i, lev)
            self.since_intra += 1

    def _segment(self, i: int, models: list, syms: list, last: bool) -> None:
        z = encode_segment(self.out, models, syms)
        if z >= ZERO_RUN - (REWIND - 1):
            self.pending.append((i, len(self.out), z, last))

    def _intra(self, i: int, m: np.ndarray, variant: int) -> None:
        fq = self.fq
        self.put(fq, 5)
        for first, last in GROUPS:
            g = m[first - 1:last]
            self.put(1, 1)
            if g.all():
                self.put(3, 2)
            elif not g.any():
                self.put(0, 2)
            else:
                self.put(1, 2)
                self.out += g.astype(np.uint8).tobytes()
        self.put(0, 1)                               # suggested_gender
        self.put(0, 1)                               # coding_type: predictive
        if self.bounds is None or not self.once:
            self.bounds = tuple(a.copy() for a in default_bounds(fq))
        imax, imin, pmax, pmin = self.bounds
        low = np.flatnonzero(m[2:]) + 3
        steps = self.steps[low]
        lev = quantise(self.vals[i, low - 1], steps)
        send_max = variant > 0 or bool((lev > imax[low]).any())
        send_min = variant > 0 or bool((lev < imin[low]).any())
        fit_max, fit_min = self._fit_inter(i, m, low, steps) if (self.fit and low.size) else (None, None)
        self.put(int(send_max), 1)
        self.put(int(send_min), 1)
        self.put(int(fit_max is not None), 1)
        self.put(int(fit_min is not None), 1)
        for table, sign, send in ((imax, 1, send_max), (imin, -1, send_min)):
            if not send:
                continue
            need = {int(f): max(int(abs(table[f])), int(max(sign * lv, 0))) for f, lv in zip(low, lev)}
            self._table(m, table, sign, {f: min(MAX_BOUND_M, _m_for(need[f], fq) + variant) for f in need})
        if fit_max is not None:
            self._table(m, pmax, 1, fit_max)
        if fit_min is not None:
            self._table(m, pmin, -1, fit_min)
        lev = np.clip(lev, imin[low], imax[low])
        b = self.hb
        hq = self.hq
        if m[0]:
            v = self.vis[i]
            lb = min(_qscalar(float(v[2]), hq), b)
            syms = [int(v[0]), int(v[1]), lb]
            self._segment(i, [15, 15, b + 1], syms, not (m[1] or low.size))
            self.put(int(v[3]), 1)
            self.pvis = [int(v[0]), int(v[1]), min(63, lb * hq)]
        if m[1]:
            e = self.exp[i]
            l1 = min(_qscalar(float(e[1]), hq), b)
            l3 = min(_qscalar(float(e[3]), hq), b)
            self._segment(i, [7, b + 1, 7, b + 1], [int(e[0]), l1, int(e[2]), l3], not low.size)
            self.put(int(e[4]), 1)
            self.put(int(e[5]), 1)
            self.pexp = [int(e[0]), min(63, l1 * hq), int(e[2]), min(63, l3 * hq)]
        if low.size:
            ns_i = (imax[low] - imin[low] + 1).astype(np.int64)
            if self.kernel is not None:      # a fresh adaptive model codes its first symbol as the uniform one
                width = int(ns_i.max()) + 1
                self._kernel_segment(i, np.tile(np.arange(width, dtype=np.int64), (ns_i.size, 1)), ns_i,
                                     lev - imin[low])
            else:
                self._segment(i, ns_i.tolist(), (lev - imin[low]).tolist(), True)
        self.prev[low] = lev * steps
        self.low = low
        self.lowcols = low - 1
        self.lowsteps = steps
        self.pmax_low = pmax[low]
        self.pmin_low = pmin[low]
        self.cur_mask = m.copy()
        ns = (pmax[low] - pmin[low] + 1).astype(np.int64)
        width = int(ns.max()) + 1 if ns.size else 1
        self.R = np.tile(np.arange(width, dtype=np.int64), (ns.size, 1))    # shared with the C kernel
        self.kn = ns
        self.rptr, self.knptr = self.R.ctypes.data, self.kn.ctypes.data
        self.inter = [self.R[j, :int(n) + 1] for j, n in enumerate(ns)]
        self.vis_inter = [adaptive(29), adaptive(29), adaptive(2 * b + 1)]
        self.exp_inter = [adaptive(13), adaptive(2 * b + 1), adaptive(13), adaptive(2 * b + 1)]
        self._row(i)

    def _kernel_segment(self, i: int, R: np.ndarray, ns: np.ndarray, syms: np.ndarray,
                        ptrs: tuple[int, int] | None = None) -> None:
        """The low-level segment of plane i coded by the C kernel (models: rows of ``R``, adapted in place)."""
        self.symbuf[:ns.size] = syms
        sp, bp, zp = self.ptrs
        rp, np_ = ptrs if ptrs is not None else (R.ctypes.data, ns.ctypes.data)
        assert self.kernel is not None               # the kernel path runs only with the kernel loaded
        nb = int(self.kernel.mpeg4fa_fba_encode(ns.size, rp, R.shape[1], np_, sp, bp, self.segbuf.shape[0], zp))
        if nb < 0:
            raise ValidationError("FBA kernel: segment buffer exceeded")   # pragma: no cover
        self.out += self.segbuf[:nb].tobytes()
        z = int(self.zrbuf[0])
        if z >= ZERO_RUN - (REWIND - 1):
            self.pending.append((i, len(self.out), z, True))

    def _table(self, m: np.ndarray, table: np.ndarray, sign: int, ms: dict[int, int]) -> None:
        """One new min/max table (§7.6): markers, then m (5 bits) for each masked FAP; ``table`` updated."""
        parts = []
        for k, f in enumerate(LOW_FAPS):
            if MARKERS[k]:
                parts.append("1")
            if m[f - 1]:
                parts.append(format(ms[f], "05b"))
                table[f] = sign * bound_from_m(ms[f], self.fq)
        self.out += "".join(parts).encode().translate(_TR)

    def _fit_inter(self, i: int, m: np.ndarray, low: np.ndarray, steps: np.ndarray):
        """New inter bounds for the planes this intra plane governs (until the next forced intra plane), as
        (m_max, m_min): each a dict FAP -> m fitted to the largest difference, or None where the default
        table is kept (§7.6 lets an intra plane send each of the two inter tables).  The choice is the cheapest
        of the four in bits: a sent table costs its markers and 5 bits per masked FAP; the inter symbols of a
        fresh adaptive model of n symbols cost sum_k log2((n + k) / (1 + c_k)) over its L symbols (c_k: earlier
        equal symbols, the same for every alphabet), so an alphabet of n costs sum_{k<L} log2(n + k) plus a
        term that does not depend on the choice."""
        T = self.mask.shape[0]
        j = min(T, i + self.every)
        same = np.flatnonzero((self.mask[i + 1:j] != m).any(axis=1))
        if same.size:
            j = i + 1 + int(same[0])
        if j - i < 2:
            return None, None
        lv = quantise(self.vals[i:j, low - 1], steps)
        d = np.diff(lv, axis=0)
        hi = np.maximum(d.max(axis=0), 0)
        lo = np.maximum(-d.min(axis=0), 0)
        fq = max(self.fq, 1)
        # smallest m with m·60 // fq >= bound  <=>  m·60 >= bound·fq (fq 0: divisor 1)
        mh_a = np.minimum(MAX_BOUND_M, -(-hi * fq // RANGE_DELTA))
        ml_a = np.minimum(MAX_BOUND_M, -(-lo * fq // RANGE_DELTA))
        pmax, pmin = self.bounds[2], self.bounds[3]  # type: ignore[index]
        hi_opts = [(None, pmax[low].astype(np.int64)), (mh_a, mh_a * RANGE_DELTA // fq)]
        lo_opts = [(None, -pmin[low].astype(np.int64)), (ml_a, ml_a * RANGE_DELTA // fq)]
        ks = np.arange(j - i - 1, dtype=np.float64)[:, None]
        table_bits = _N_MARKERS + 5 * low.size
        best = None
        for mh, bh in hi_opts:
            if mh is None and (bh < hi).any():
                continue                      # the default would not hold a difference: an intra plane
            for ml, bl in lo_opts:
                if ml is None and (bl < lo).any():
                    continue
                n = (bh + bl + 1).astype(np.float64)
                bits = float(np.log2(n[None, :] + ks).sum()) + table_bits * ((mh is not None) + (ml is not None))
                if best is None or bits < best[0]:
                    best = (bits, mh, ml)
        if best is None:
            return None, None
        fs = [int(f) for f in low]
        _, mh, ml = best
        return (None if mh is None else dict(zip(fs, mh.tolist())),
                None if ml is None else dict(zip(fs, ml.tolist())))

    def _inter(self, i: int, lev: np.ndarray) -> None:
        b = self.hb
        hq = self.hq
        m = self.mask[i]
        if m[0]:
            v = self.vis[i]
            p = self.pvis
            lb = _qscalar(float(v[2] - p[2]), hq)
            lb = max(-b, min(b, lb))
            syms = [int(v[0]) - p[0] + 14, int(v[1]) - p[1] + 14, lb + b]
            self._segment(i, self.vis_inter, syms, not (m[1] or self.low.size))
            self.put(int(v[3]), 1)
            self.pvis = [int(v[0]), int(v[1]), min(63, max(0, p[2] + lb * hq))]
        if m[1]:
            e = self.exp[i]
            p = self.pexp
            l1 = max(-b, min(b, _qscalar(float(e[1] - p[1]), hq)))
            l3 = max(-b, min(b, _qscalar(float(e[3] - p[3]), hq)))
            syms = [int(e[0]) - p[0] + 6, l1 + b, int(e[2]) - p[2] + 6, l3 + b]
            self._segment(i, self.exp_inter, syms, not self.low.size)
            self.put(int(e[4]), 1)
            self.put(int(e[5]), 1)
            self.pexp = [int(e[0]), min(63, max(0, p[1] + l1 * hq)), int(e[2]), min(63, max(0, p[3] + l3 * hq))]
        low = self.low
        if low.size:
            syms = lev - self.pmin_low
            if self.kernel is not None:
                self._kernel_segment(i, self.R, self.kn, syms, (self.rptr, self.knptr))
            else:
                self._segment(i, self.inter, syms.tolist(), True)
            self.prev[low] += lev * self.lowsteps
        self._row(i)

    def _row(self, i: int) -> None:
        m = self.mask[i]
        low = self.low
        self.rec_vals[i, self.lowcols] = self.prev[low]
        self.rec_vis[i] = (*self.pvis, int(self.vis[i, 3])) if m[0] else (0, 0, 0, 0)
        self.rec_exp[i] = (*self.pexp, int(self.exp[i, 4]), int(self.exp[i, 5])) if m[1] else (0,) * 6


_PREFIX_BITS = bytes([0] * 23 + [1])
_N_MARKERS = int(np.count_nonzero(MARKERS))
_TR = bytes.maketrans(b"01", b"\x00\x01")


def _check_args(stream: FapStream, quant: int, intra_every: int | None, alphabet_defaults: str) -> int:
    if not isinstance(stream, FapStream):
        raise ValidationError(f"write_fba takes a FapStream, not {type(stream).__name__}")
    if isinstance(quant, bool) or not isinstance(quant, (int, np.integer)) or not 0 <= quant <= 31:
        raise ValidationError(f"quant must be an integer 0..31 (fap_quant, 5 bits; §7.3), not {quant!r}")
    _options.check("alphabet_defaults", alphabet_defaults)     # D15 (the table: mpeg4fa.options)
    if intra_every is None:
        return max(1, int(round(float(stream.fps))))
    if isinstance(intra_every, bool) or not isinstance(intra_every, (int, np.integer)) or intra_every < 1:
        raise ValidationError(f"intra_every must be an integer >= 1, not {intra_every!r}")
    return int(intra_every)


def encode_fba(stream: FapStream, *, quant: int = DEFAULT_QUANT, intra_every: int | None = None,
               alphabet_defaults: str = "per_intra", kernel: bool = True) -> tuple[bytes, FapStream]:
    """Code ``stream`` as an FBA bitstream: (bytes, reconstructed FapStream), where the reconstruction is
    exactly what :func:`~mpeg4fa.fba.read_fba` returns for those bytes (with the same
    ``alphabet_defaults``).  ``quant``: fap_quant 0..31 (default ``DEFAULT_QUANT`` = 16; 1 = the standard's QP
    steps, near-lossless; 0 = steps of 1 FAP unit); ``intra_every``: planes
    between intra planes (default: one per second).  The stream is checked first (D10: values beyond the
    bitstream limit ±1860·QP are errors).  ``kernel``: code inter segments with the compiled kernel when it is
    built (the same bytes)."""
    every = _check_args(stream, quant, intra_every, alphabet_defaults)
    check_values(stream, "default")     # D10: refuses what cannot be coded; the reader repeats the warnings
    enc = _Encoder(stream, int(quant), every, alphabet_defaults, kernel)
    enc.run()
    T = stream.n_frames
    rec = FapStream(
        fps=enc.fps, frame_numbers=np.array(stream.frame_numbers, np.int64), mask=np.array(stream.mask, bool),
        values=enc.rec_vals, viseme=enc.rec_vis, expression=enc.rec_exp,
        source=stream.source, record_lines=np.zeros(T, np.int32), warnings=list(enc.warnings))
    data = np.packbits(np.frombuffer(bytes(enc.out), np.uint8)).tobytes()
    return data, rec


def write_fba(stream: FapStream, path: str | os.PathLike, *, quant: int = DEFAULT_QUANT, intra_every: int | None = None,
              alphabet_defaults: str = "per_intra", reconstructed: str | os.PathLike | None = None) -> FapStream:
    """Write ``stream`` to ``path`` as an FBA bitstream (atomically; see :func:`encode_fba`) and return the
    reconstructed stream, so that ``read_fba(path) == write_fba(s, path)``.  ``reconstructed``: also write
    that stream as a .fap file (what the decoder will see; as the visage encoder does)."""
    data, rec = encode_fba(stream, quant=quant, intra_every=intra_every, alphabet_defaults=alphabet_defaults)
    if reconstructed is not None:
        write_fap(rec, reconstructed)
    with atomic_open(path, "wb") as f:
        f.write(data)
    return rec


__all__ = ["encode_fba", "write_fba", "quantise"]
