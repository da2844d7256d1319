"""Reading scene text and files: :func:`parse` and :func:`load` (D9 format detection, limits, gzip, UTF-8)."""

from __future__ import annotations

import gzip
import io
import os
import zlib
from pathlib import Path

from ..errors import LimitError, ParseError, UnsupportedError
from .nodes import Scene
from ..limits import default_limits
from .parser import Limits, Parser

FORMATS = ("auto", "vrml", "bt")


def parse(text: str | bytes, source: str = "<string>", *, format: str = "auto", limits: Limits | None = None,
          strict_bifs: bool = False) -> Scene:
    """Parse VRML97 (``#VRML V2.0 utf8``) or BT text into a :class:`Scene`.

    ``format``: ``"auto"`` (D9: the VRML97 header → VRML, any other ``#VRML`` header refused, else BT),
    ``"vrml"`` or ``"bt"`` (forced; the header is then optional).  Bytes are decoded as UTF-8 (an invalid
    byte is a ParseError with its byte offset).  ``limits``: :class:`Limits` (defaults are
    safe for untrusted input).  ``strict_bifs``: refuse the D17 field-name aliases.
    Raises :class:`ParseError` (``source:line:col``), :class:`LimitError` or :class:`UnsupportedError`.
    """
    if format not in FORMATS:
        raise UnsupportedError(f"unknown scene format {format!r} (expected one of {', '.join(FORMATS)})")
    if isinstance(text, (bytes, bytearray)):
        _sniff_binary(bytes(text[:64]), source)
        text = decode_bytes(bytes(text), source)
    elif not isinstance(text, str):
        raise TypeError(f"parse() takes str or bytes, not {type(text).__name__}")
    return Parser(text, source, format, limits or default_limits(), strict_bifs).parse()


_GZIP_MAGIC = b"\x1f\x8b"


def _sniff_binary(head: bytes, source: str) -> None:
    """Refuse binary BIFS / MP4 / XMT inputs with a clear message (D9)."""
    if len(head) >= 8 and head[4:8] in (b"ftyp", b"moov", b"mdat", b"free", b"skip"):
        raise UnsupportedError(f"{source}: an MP4 file (binary BIFS) is not supported; convert it to BT with "
                               "GPAC (MP4Box -bt) (D9)")
    stripped = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if stripped.startswith(b"<"):
        raise UnsupportedError(f"{source}: XMT/XML scenes are not supported; convert them to BT or VRML97 (D9)")


def decode_bytes(data: bytes, source: str) -> str:
    """UTF-8 (BOM skipped); an invalid byte is a ParseError with its byte offset."""
    if b"\x00" in data[:4096]:
        nul = data.index(b"\x00")
        raise UnsupportedError("a NUL byte: a binary file (binary BIFS is not supported, D9)", source=source,
                               byte_offset=nul)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParseError(f"not valid UTF-8 (byte 0x{data[exc.start]:02x}); scene text must be UTF-8",
                         source=source, byte_offset=exc.start) from None


def read_bytes(path: str | os.PathLike, max_bytes: int) -> bytes:
    """The file's bytes, gunzipped when it starts with the gzip magic; sizes checked before reading all."""
    p = Path(path)
    source = str(path)
    try:
        size = p.stat().st_size
        if size > max_bytes:
            raise LimitError(f"file has {size} bytes, more than max_bytes={max_bytes}", source=source,
                             byte_offset=max_bytes)
        with open(p, "rb") as f:
            head = f.read(2)
            if head == _GZIP_MAGIC:
                # no seek: a pipe (``<(zcat ...)``, a FIFO) reads like a file (issue #29)
                return _gunzip(_Prefixed(head, f), max_bytes, source)
            data = head + f.read(max_bytes + 1 - len(head))
            if len(data) > max_bytes:
                raise LimitError(f"file has more than max_bytes={max_bytes} bytes", source=source,
                                 byte_offset=max_bytes)
            return data
    except OSError as exc:
        raise ParseError(f"cannot read: {exc.strerror or exc}", source=source) from None


class _Prefixed(io.RawIOBase):
    """A read-only stream: ``head`` then the rest of ``f`` (bytes already read from an unseekable file)."""

    def __init__(self, head: bytes, f) -> None:
        self._head, self._f, self._n = head, f, 0

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        if self._head:
            k = min(len(b), len(self._head))
            b[:k] = self._head[:k]
            self._head = self._head[k:]
        else:
            data = self._f.read(len(b))
            k = len(data)
            b[:k] = data
        self._n += k
        return k

    def tell(self) -> int:
        return self._n


def _gunzip(f, max_bytes: int, source: str) -> bytes:
    chunks = []
    total = 0
    try:
        with gzip.GzipFile(fileobj=f, mode="rb") as gz:
            while True:
                chunk = gz.read(1 << 20)
                if not chunk:
                    break
                total += len(chunk)
                if total > max_bytes:
                    raise LimitError(f"decompressed size exceeds max_bytes={max_bytes}", source=source,
                                     byte_offset=max_bytes)
                chunks.append(chunk)
    except (OSError, EOFError, zlib.error) as exc:
        raise ParseError(f"corrupt gzip data: {exc}", source=source, byte_offset=f.tell()) from None
    return b"".join(chunks)


def load(path: str | os.PathLike, *, format: str = "auto", limits: Limits | None = None,
         strict_bifs: bool = False) -> Scene:
    """Read a scene file: ``.wrl``, ``.wrl.gz`` (gzip by magic bytes, any name), ``.bt``.

    Bytes are decoded as UTF-8 (invalid → ParseError with the byte offset); the file-size limit is checked
    before the whole file is read (and on the decompressed size).  Other arguments as :func:`parse`.
    """
    limits = limits or default_limits()
    if format not in FORMATS:
        raise UnsupportedError(f"unknown scene format {format!r} (expected one of {', '.join(FORMATS)})")
    source = str(path)
    data = read_bytes(path, limits.max_bytes)
    _sniff_binary(data[:64], source)
    text = decode_bytes(data, source)
    return parse(text, source, format=format, limits=limits, strict_bifs=strict_bifs)
