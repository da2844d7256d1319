"""Bit-level I/O for the FBA bitstream (MPEG4-FBA.md §7.1, DECISIONS.md D15.2, D15.9).

- :class:`BitReader`: MSB-first bits of a byte source (bytes, or a binary file read in windows so that a
  stream of any length is read in bounded memory).  ``data`` holds the window's bytes followed by 4 zero
  bytes (so a 32-bit word can always be loaded), ``nbits`` the number of real bits in it, ``base`` the absolute
  bit offset of ``data[0]`` (a multiple of 8) and ``pos`` the bit position within the window.
- :class:`BitstreamError` / :class:`BitstreamUnsupported`: errors positioned at a byte offset, shown as
  ``file:@OFFSET`` (the bit within the byte goes into the message where it helps).
"""

from __future__ import annotations

from typing import IO

from ..errors import ParseError, UnsupportedError

#: Bytes read from a file per refill.
READ_BYTES = 1 << 16
_PAD = bytes(8)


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


class BitReader:
    """MSB-first reader of fixed-length fields over a window of the source.

    ``tell()`` is the absolute bit offset.  ``ensure(n)`` refills the window so that at least ``n`` bits
    follow ``pos`` when the source has them (called at each plane start; a plane is far shorter).
    """

    def __init__(self, source: bytes | IO[bytes], name: str = "<bytes>") -> None:
        self.name = name
        self.file: IO[bytes] | None = None
        if isinstance(source, (bytes, bytearray, memoryview)):
            raw = bytes(source)
            self.eof = True
            self.total_bytes = len(raw)
        else:
            self.file = source
            raw = b""
            self.eof = False
            self.total_bytes = 0
        self.data = raw + _PAD
        self.nbits = 8 * len(raw)
        self.base = 0
        self.pos = 0

    def ensure(self, n: int) -> None:
        """Make at least ``n`` bits available after ``pos`` (fewer only at the end of the source)."""
        while not self.eof and self.nbits - self.pos < n:
            chunk = self.file.read(READ_BYTES)  # type: ignore[union-attr]
            keep = max(0, (self.pos >> 3) - 8)         # whole bytes before pos that may go (a little history)
            raw = self.data[keep:self.nbits >> 3]
            self.base += 8 * keep
            self.pos -= 8 * keep
            if not chunk:
                self.eof = True
            else:
                self.total_bytes += len(chunk)
                raw += chunk
            self.data = raw + _PAD
            self.nbits = 8 * len(raw)

    def tell(self) -> int:
        return self.base + self.pos

    def available(self) -> int:
        return self.nbits - self.pos

    def truncated(self, what: str) -> BitstreamError:
        return BitstreamError(f"the stream ends inside {what} (truncated; D15.2)", self.name, self.base + self.nbits)

    def read(self, n: int, what: str = "a field") -> int:
        """An n-bit unsigned field (n <= 32), MSB first (no stuffing: fixed-length fields)."""
        p = self.pos
        if p + n > self.nbits:
            self.ensure(n)
            p = self.pos
            if p + n > self.nbits:
                raise self.truncated(what)
        b = p >> 3
        w = int.from_bytes(self.data[b:b + 5], "big")
        self.pos = p + n
        return (w >> (40 - (p & 7) - n)) & ((1 << n) - 1)

    def bit(self, p: int) -> int:
        """The bit at window position ``p`` (0 past the end)."""
        return (self.data[p >> 3] >> (7 - (p & 7))) & 1 if p < self.nbits else 0

    def peek_aligned32(self) -> int | None:
        """The 32 bits at the next byte boundary (None when fewer remain), without consuming them."""
        self.ensure(64)
        p = self.pos + (-self.tell() % 8)
        if p + 32 > self.nbits:
            return None
        return int.from_bytes(self.data[p >> 3:(p >> 3) + 4], "big")

    def align(self) -> None:
        self.pos += -(self.tell()) % 8
