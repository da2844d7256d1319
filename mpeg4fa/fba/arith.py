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

Start-code emulation (D15.9).  Inside a segment a 1 is stuffed after every 22 consecutive 0 bits.  The decoder
checks before each bit it reads (a 0 where the stuffed 1 must be is an error); the encoder stuffs right after
the 22nd zero, also when that zero is the segment's last bit (the decoder then removes the stuffed bit
during its read-ahead, and the rewind lands just after it).  The read-ahead of 14 bits after a segment runs
the same check over the bits that follow; the encoder (``writer``) makes sure that never fires.
"""

from __future__ import annotations

import numpy as np

from .bits import BitReader, BitstreamError
from .tables import HALF, MAX_FREQUENCY, Q1, Q3, REWIND, TOP, ZERO_RUN

Model = "int | np.ndarray"


def adaptive(n: int) -> np.ndarray:
    """A fresh adaptive model of ``n`` symbols, uniform (f = 1 each; §7.7)."""
    return np.arange(n + 1, dtype=np.int64)


def adapt(r: np.ndarray, s: int) -> np.ndarray:
    """The model after symbol ``s`` (§7.7): halve all frequencies when the total is MAX_FREQUENCY, then add 1
    to f[s] (c[0..s] += 1).  Returns the array (a new one after halving)."""
    n = r.shape[0] - 1
    if r[n] == MAX_FREQUENCY:
        f = (np.diff(r) + 1) // 2
        r = np.concatenate((np.zeros(1, np.int64), np.cumsum(f)))
    r[n - s:] += 1
    return r


def decode_segment(rd: BitReader, models: list, syms: list) -> None:
    """Decode one arithmetic segment: one symbol per entry of ``models`` (int = uniform, array = adaptive,
    adapted in place in the list), appended to ``syms``; then rewind 14 bits.  Errors: truncated stream,
    start-code emulation, corrupt data (a code value outside the model), as :class:`BitstreamError`."""
    bits = rd.bits
    pos = rd.pos
    start = pos
    low = 0
    high = TOP
    zr = 0
    code = 0
    try:
        for _ in range(16):
            if zr >= ZERO_RUN:
                if not bits[pos]:
                    raise _emulation(rd, pos)
                pos += 1
                zr = 0
            b = bits[pos]
            pos += 1
            if b:
                zr = 0
            else:
                zr += 1
            code = (code << 1) | b
        for i, m in enumerate(models):
            rng = high - low + 1
            if m.__class__ is int:
                n = m
                t = ((code - low + 1) * n - 1) // rng
                s = n - t - 1
                if s < 0 or s >= n:
                    raise _corrupt(rd, pos)
                hi_c = n - s
                lo_c = hi_c - 1
                total = n
            else:
                n = m.shape[0] - 1
                total = m.item(n)
                t = ((code - low + 1) * total - 1) // rng
                k = int(m.searchsorted(t, "right"))
                if k < 1 or k > n:
                    raise _corrupt(rd, pos)
                s = n - k
                hi_c = m.item(k)
                lo_c = m.item(k - 1)
                if total == MAX_FREQUENCY:
                    models[i] = adapt(m, s)
                else:
                    m[k:] += 1
            high = low + rng * hi_c // total - 1
            low = low + rng * lo_c // total
            syms.append(s)
            while True:
                if high < HALF:
                    pass
                elif low >= HALF:
                    low -= HALF
                    high -= HALF
                    code -= HALF
                elif low >= Q1 and high < Q3:
                    low -= Q1
                    high -= Q1
                    code -= Q1
                else:
                    break
                low <<= 1
                high = (high << 1) | 1
                if zr >= ZERO_RUN:
                    if not bits[pos]:
                        raise _emulation(rd, pos)
                    pos += 1
                    zr = 0
                b = bits[pos]
                pos += 1
                if b:
                    zr = 0
                else:
                    zr += 1
                code = (code << 1) | b
    except IndexError:
        rd.pos = start
        raise rd.truncated("an arithmetic segment") from None
    rd.pos = pos - REWIND


def _emulation(rd: BitReader, pos: int) -> BitstreamError:
    at = rd.base + pos
    return BitstreamError(f"start-code emulation: a 0 at bit {at % 8} where the stuffed 1 must follow "
                          f"{ZERO_RUN} zero bits in an arithmetic segment (D15.9)", rd.name, at)


def _corrupt(rd: BitReader, pos: int) -> BitstreamError:
    at = rd.base + pos
    return BitstreamError("corrupt arithmetic data: the code value lies outside the model (§7.7)", rd.name, at)


def encode_segment(out: bytearray, models: list, syms: list) -> int:
    """Append one arithmetic segment coding ``syms[i]`` with ``models[i]`` (adaptive ones adapted in place
    in the list) to ``out`` (one byte per bit), with emulation prevention and the flush.  Returns the number
    of 0 bits at the end of the segment (the writer checks the decoder's read-ahead with it)."""
    low = 0
    high = TOP
    opp = 0
    zr = 0
    append = out.append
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
        while True:
            if high < HALF:
                b = 0
            elif low >= HALF:
                b = 1
                low -= HALF
                high -= HALF
            elif low >= Q1 and high < Q3:
                opp += 1
                low -= Q1
                high -= Q1
                low <<= 1
                high = (high << 1) | 1
                continue
            else:
                break
            low <<= 1
            high = (high << 1) | 1
            # emit b and the pending opposite bits, stuffing a 1 after 22 zeros
            nb = 1 - b
            for v in (b,) + (nb,) * opp if opp else (b,):
                append(v)
                if v:
                    zr = 0
                else:
                    zr += 1
                    if zr == ZERO_RUN:
                        append(1)
                        zr = 0
            opp = 0
    opp += 1
    b = 0 if low < Q1 else 1
    nb = 1 - b
    for v in (b,) + (nb,) * opp:
        append(v)
        if v:
            zr = 0
        else:
            zr += 1
            if zr == ZERO_RUN:
                append(1)
                zr = 0
    return zr
