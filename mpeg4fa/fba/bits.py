"""Bit-level I/O for the FBA bitstream (MPEG4-FBA.md §7.1, DECISIONS.md D15.2, D15.9).

- :class:`BitReader`: MSB-first bits of a byte source (bytes, or a binary file read in windows so that a
  stream of any length is read in bounded memory).  Bits are held as a ``bytes`` object of 0/1 values
  (one byte per bit) so the arithmetic decoder can index them directly; ``base`` is the absolute bit offset of
  ``bits[0]``.
- :class:`BitWriter`: collects bits (one byte per bit) and packs them at the end.
- :class:`BitstreamError` / :class:`BitstreamUnsupported`: errors positioned at a byte offset, shown as
  ``file:@OFFSET`` (the bit within the byte goes into the message where it helps).
"""

from __future__ import annotations

from typing import IO

import numpy as np

from ..errors import ParseError, UnsupportedError

#: Bytes read from a file per refill (the window holds at most about twice this many bits).
READ_BYTES = 1 << 16


class BitstreamError(ParseError):
    """A malformed FBA bitstream, at byte ``byte_offset`` (``file:@OFFSET: error: ...``)."""

    def __init__(self, msg: str, source: str, bit_offset: int) -> None:
        super().__init__(msg, source=source, byte_offset=max(0, bit_offset) // 8)
        self.bit_offset = max(0, bit_offset)

    def location(self) -> str:
        return f"{self.source}:@{self.byte_offset}"


class BitstreamUnsupported(UnsupportedError):
    """A valid bitstream feature mpeg4fa does not decode (DCT planes, BAP planes; D15.3, D15.4)."""

    def __init__(self, msg: str, source: str, bit_offset: int) -> None:
        super().__init__(msg)
        self.source = source
        self.bit_offset = max(0, bit_offset)
        self.byte_offset = self.bit_offset // 8

    def location(self) -> str:
        return f"{self.source}:@{self.byte_offset}"


def where(bit_offset: int) -> str:
    """'bit B of byte N' for messages."""
    return f"bit {bit_offset % 8} of byte {bit_offset // 8}"


def unpack(data: bytes) -> bytes:
    """Bytes -> one byte (0/1) per bit, MSB first."""
    return np.unpackbits(np.frombuffer(data, np.uint8)).tobytes()


class BitReader:
    """MSB-first reader of fixed-length fields over a window of unpacked bits.

    ``pos`` indexes ``bits``; ``tell()`` is the absolute bit offset.  ``ensure(n)`` refills the window so
    that at least ``n`` bits follow ``pos`` when the source has them (called at each plane start).
    """

    def __init__(self, source: bytes | IO[bytes], name: str = "<bytes>") -> None:
        self.name = name
        self.file: IO[bytes] | None = None
        if isinstance(source, (bytes, bytearray, memoryview)):
            self.bits = unpack(bytes(source))
            self.eof = True
            self.total_bytes = len(source)
        else:
            self.file = source
            self.bits = b""
            self.eof = False
            self.total_bytes = 0
        self.base = 0
        self.pos = 0

    # ------------------------------------------------------------------ window
    def ensure(self, n: int) -> None:
        """Make at least ``n`` bits available after ``pos`` (fewer only at the end of the source)."""
        while not self.eof and len(self.bits) - self.pos < n:
            chunk = self.file.read(READ_BYTES)  # type: ignore[union-attr]
            keep = max(0, self.pos - 64)          # a little history for rewinds
            self.base += keep
            self.pos -= keep
            if not chunk:
                self.eof = True
                self.bits = self.bits[keep:]
                break
            self.total_bytes += len(chunk)
            self.bits = self.bits[keep:] + unpack(chunk)

    def tell(self) -> int:
        return self.base + self.pos

    def available(self) -> int:
        return len(self.bits) - self.pos

    def at_end(self) -> bool:
        self.ensure(1)
        return self.pos >= len(self.bits)

    def truncated(self, what: str) -> BitstreamError:
        return BitstreamError(f"the stream ends inside {what} (truncated; D15.2)", self.name,
                              self.base + len(self.bits))

    # ------------------------------------------------------------------ fields
    def read(self, n: int, what: str = "a field") -> int:
        """An n-bit unsigned field, MSB first (no stuffing: fixed-length fields)."""
        p = self.pos
        if p + n > len(self.bits):
            self.ensure(n)
            p = self.pos
            if p + n > len(self.bits):
                raise self.truncated(what)
        v = 0
        for b in self.bits[p:p + n]:
            v = (v << 1) | b
        self.pos = p + n
        return v

    def peek_aligned32(self) -> int | None:
        """The 32 bits at the next byte boundary (None when fewer remain), without consuming them."""
        self.ensure(64)
        a = -(self.tell()) % 8
        p = self.pos + a
        if p + 32 > len(self.bits):
            return None
        v = 0
        for b in self.bits[p:p + 32]:
            v = (v << 1) | b
        return v

    def align(self) -> None:
        self.pos += -(self.tell()) % 8


class BitWriter:
    """Collects bits (one byte per bit) for :meth:`getvalue` to pack (MSB first, last byte padded with 0)."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def write(self, value: int, n: int) -> None:
        """The n low bits of ``value``, MSB first."""
        for i in range(n - 1, -1, -1):
            self.buf.append((value >> i) & 1)

    def tell(self) -> int:
        return len(self.buf)

    def pad_ones(self) -> None:
        """1-bits up to the next byte boundary (the encoder's padding before a start code, §7.1)."""
        self.buf.extend(b"\x01" * (-len(self.buf) % 8))

    def getvalue(self) -> bytes:
        return np.packbits(np.frombuffer(bytes(self.buf), np.uint8)).tobytes()
