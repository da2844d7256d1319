"""Syntax-based arithmetic coding of the FBA bitstream (MPEG4-FBA.md §7.7, DECISIONS.md D15.9), pure Python.

Models.  A model of an alphabet of ``n`` symbols is either the int ``n`` (a uniform model that never adapts:
every intra model, since each codes one symbol per plane after a reset, §7.7) or an adaptive model: a (n+1,)
int64 array ``r`` holding the cumulative table reversed, ``r[j] = c[n - j]`` (so ``r[0] = 0`` and
``r[n] = c[0]`` = the total; ``r`` is non-decreasing and can be searched with ``searchsorted``).  Symbol s owns
``[c[s+1], c[s]) = [r[n-s-1], r[n-s])``.

Segments.  Each segment starts with a reset (low 0, high TOP, zero run 0, 16 bits into the code value) and
ends with the encoder's flush.  The decoder reads 16 bits ahead; every renormalisation shift reads one more.
The encoder's flush writes a decision bit and then ``opposite + 1`` opposite bits (the H.263 flush), so a
segment holds ``shifts + 2`` bits and the decoder has read exactly 14 bits past its end: the fixed 14-bit
rewind of §7.7 lands on the first bit after the segment.

Renormalisation in one step.  The loop of §7.7 shifts first while the top bits of low and high agree (the
"high < HALF" and "low >= HALF" cases: a shift with the top bit dropped), then while low = 01… and high =
10… (the Q1 case: the second bit is dropped).  Both counts follow from low and high alone, so the decoder reads
all the shifted-in bits at once; the result is the same as the bit-by-bit loop.

Start-code emulation (D15.9).  Inside a segment a 1 is stuffed after every 22 consecutive 0 bits.  The decoder
checks before each bit it reads (a 0 where the stuffed 1 must be is an error); the encoder stuffs right after
the 22nd zero, also when that zero is the segment's last bit (the decoder then removes the stuffed bit
during its read-ahead, and the rewind lands just after it).  The read-ahead of 14 bits after a segment runs
the same check over the bits that follow; the encoder (``writer``) makes sure that never fires.
"""

from __future__ import annotations

import numpy as np

from .bits import BitReader, BitstreamError
from .tables import HALF, MAX_FREQUENCY, REWIND, TOP, ZERO_RUN

_M16 = 0xFFFF
_M15 = 0x7FFF


def adaptive(n: int) -> np.ndarray:
    """A fresh adaptive model of ``n`` symbols, uniform (f = 1 each; §7.7)."""
    return np.arange(n + 1, dtype=np.int64)


def adapt(r: np.ndarray, s: int) -> np.ndarray:
    """The model after symbol ``s`` (§7.7): halve all frequencies when the total is MAX_FREQUENCY, then add 1
    to f[s] (c[0..s] += 1).  Changes ``r`` in place and returns it."""
    n = r.shape[0] - 1
    if r[n] == MAX_FREQUENCY:
        f = (np.diff(r) + 1) // 2
        r[1:] = np.cumsum(f)              # in place: the model may be a row of the kernel's table
    r[n - s:] += 1
    return r


def _slow_bits(rd: BitReader, pos: int, zr: int, k: int) -> tuple[int, int, int]:
    """k bits from window position ``pos`` one at a time with the stuffing rule: (value, pos, zero run)."""
    v = 0
    nbits = rd.nbits
    for _ in range(k):
        if pos >= nbits:                 # read-ahead past the end of the stream: 1-bits (checked after the rewind)
            if not rd.eof:
                raise rd.truncated("an arithmetic segment")
            v = (v << 1) | 1
            pos += 1
            zr = 0
            continue
        if zr >= ZERO_RUN:
            if not rd.bit(pos):
                at = rd.base + pos
                raise BitstreamError(f"start-code emulation: a 0 at bit {at % 8} where the stuffed 1 must follow "
                                     f"{ZERO_RUN} zero bits in an arithmetic segment (D15.9)", rd.name, at)
            pos += 1
            zr = 0
            if pos >= nbits:
                v = (v << 1) | 1
                pos += 1
                continue
        b = rd.bit(pos)
        pos += 1
        zr = 0 if b else zr + 1
        v = (v << 1) | b
    return v, pos, zr


def _corrupt(rd: BitReader, pos: int) -> BitstreamError:
    at = rd.base + pos
    return BitstreamError("corrupt arithmetic data: the code value lies outside the model (§7.7)", rd.name, at)


def decode_segment(rd: BitReader, models: list, syms: list) -> None:
    """Decode one arithmetic segment: one symbol per entry of ``models`` (int = uniform, array = adaptive,
    adapted in place in the list), appended to ``syms``; then rewind 14 bits.  Errors: truncated stream,
    start-code emulation, corrupt data, as :class:`BitstreamError`."""
    data = rd.data
    nbits = rd.nbits
    pos = rd.pos
    code, pos, zr = _slow_bits(rd, pos, 0, 16)
    low = 0
    high = TOP
    for i, m in enumerate(models):
        rng = high - low + 1
        if m.__class__ is int:
            t = ((code - low + 1) * m - 1) // rng
            hi_c = t + 1                     # symbol s = m - t - 1 owns [m - s - 1, m - s) = [t, t + 1)
            if t < 0 or t >= m:
                raise _corrupt(rd, pos)
            syms.append(m - hi_c)
            high = low + rng * hi_c // m - 1
            low = low + rng * t // m
        else:
            n = m.shape[0] - 1
            total = m.item(n)
            t = ((code - low + 1) * total - 1) // rng
            k = int(m.searchsorted(t + 1))   # entries <= t
            if k < 1 or k > n:
                raise _corrupt(rd, pos)
            hi_c = m.item(k)
            lo_c = m.item(k - 1)
            syms.append(n - k)
            if total == MAX_FREQUENCY:
                models[i] = adapt(m, n - k)
            else:
                m[k:] += 1
            high = low + rng * hi_c // total - 1
            low = low + rng * lo_c // total
        # renormalise: k1 shifts while the top bits agree, then k2 shifts while low = 01.., high = 10..
        x = low ^ high
        k1 = 16 - x.bit_length()
        if k1:
            low = (low << k1) & _M16
            high = ((high << k1) | ((1 << k1) - 1)) & _M16
        y = low & ~high & _M15
        k2 = 15 - ((~y) & _M15).bit_length()
        kk = k1 + k2
        if not kk:
            continue
        if zr + kk < ZERO_RUN and pos + kk <= nbits:
            b = pos >> 3
            w = int.from_bytes(data[b:b + 4], "big")
            v = (w >> (32 - (pos & 7) - kk)) & ((1 << kk) - 1)
            pos += kk
            zr = zr + kk if not v else (v & -v).bit_length() - 1
        else:
            v, pos, zr = _slow_bits(rd, pos, zr, kk)
        if k1:
            code = ((code << k1) | (v >> k2)) & _M16
        if k2:
            mk = (1 << k2) - 1
            low = (low & HALF) | ((low << k2) & _M15)
            high = (high & HALF) | ((high << k2) & _M15) | mk
            code = (code & HALF) | ((code << k2) & _M15) | (v & mk)
    if pos - REWIND > nbits:
        raise rd.truncated("an arithmetic segment")
    rd.pos = pos - REWIND


_BITS: dict = {}


def _bits(v: int, k: int) -> bytes:
    """The k low bits of v as k bytes 0/1 (MSB first)."""
    key = (v, k)
    b = _BITS.get(key)
    if b is None:
        b = format(v & ((1 << k) - 1), f"0{k}b").encode().translate(_TR) if k else b""
        if len(_BITS) < 1 << 16:
            _BITS[key] = b
    return b


_TR = bytes.maketrans(b"01", b"\x00\x01")


def _emit(out: bytearray, chunk: bytes, zr: int) -> int:
    """Append ``chunk`` (bytes 0/1) with eager stuffing (a 1 after every 22nd consecutive 0); returns the new
    zero run."""
    n = len(chunk)
    last1 = chunk.rfind(1)
    if zr + n < ZERO_RUN or (last1 >= 0 and chunk.find(1) + zr < ZERO_RUN and b"\x00" * ZERO_RUN not in chunk):
        out += chunk
        return zr + n if last1 < 0 else n - 1 - last1
    for v in chunk:
        out.append(v)
        if v:
            zr = 0
        else:
            zr += 1
            if zr == ZERO_RUN:
                out.append(1)
                zr = 0
    return zr


def encode_segment(out: bytearray, models: list, syms: list) -> int:
    """Append one arithmetic segment coding ``syms[i]`` with ``models[i]`` (adaptive ones adapted in place
    in the list) to ``out`` (one byte per bit), with emulation prevention and the flush.  Returns the number
    of 0 bits at the end of the segment (the writer checks the decoder's read-ahead with it)."""
    low = 0
    high = TOP
    opp = 0
    zr = 0
    for i, m in enumerate(models):
        s = syms[i]
        rng = high - low + 1
        if m.__class__ is int:
            total = m
            hi_c = m - s
            lo_c = hi_c - 1
        else:
            n = m.shape[0] - 1
            total = m.item(n)
            k = n - s
            hi_c = m.item(k)
            lo_c = m.item(k - 1)
            if total == MAX_FREQUENCY:
                models[i] = adapt(m, s)
            else:
                m[k:] += 1
        high = low + rng * hi_c // total - 1
        low = low + rng * lo_c // total
        x = low ^ high
        k1 = 16 - x.bit_length()
        if k1:
            top = low >> (16 - k1)                 # the k1 bits shifted out (equal in low and high)
            first = top >> (k1 - 1)
            if opp:
                chunk = _bits(first, 1) + (b"\x00" if first else b"\x01") * opp + _bits(top, k1 - 1)
                opp = 0
            else:
                chunk = _bits(top, k1)
            zr = _emit(out, chunk, zr)
            low = (low << k1) & _M16
            high = ((high << k1) | ((1 << k1) - 1)) & _M16
        y = low & ~high & _M15
        k2 = 15 - ((~y) & _M15).bit_length()
        if k2:
            opp += k2
            low = (low & HALF) | ((low << k2) & _M15)
            high = (high & HALF) | ((high << k2) & _M15) | ((1 << k2) - 1)
    opp += 1
    if low < 16384:
        chunk = b"\x00" + b"\x01" * opp
    else:
        chunk = b"\x01" + b"\x00" * opp
    return _emit(out, chunk, zr)
