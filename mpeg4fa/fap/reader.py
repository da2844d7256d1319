"""ASCII .fap reader (MPEG4-FBA.md §6.1, DECISIONS.md D6, D10, D14).

- :func:`read_fap` / :func:`parse_fap`: the whole file into one :class:`FapStream`;
- :func:`iter_fap`: a file as a sequence of FapStream chunks of at most ``chunk`` records, in O(chunk) memory.

Reading steps (D14): 1. choose the codec (UTF-8, BOM skipped, else Latin-1) and normalise line ends (LF,
CRLF, CR) — on bytes; 2. find the content lines with numpy, dropping blank and ``#`` lines; 3. the first is
the header; 4. version rules; 6–10. the rest are (mask line, value line) records, parsed in blocks by
:mod:`._records` (vectorised, with an exact reference path for positions); 5. the header frame count is
compared with the records (warning).
"""

from __future__ import annotations

import codecs
import io
import math
import os
from collections.abc import Iterator
from decimal import Decimal, InvalidOperation
from typing import IO

import numpy as np

from ..errors import Diagnostic, LimitError, ParseError, UnsupportedError, ValidationError
from . import checks as C
from ._records import NUM_RE, TOKEN_RE, Chunk, Context, parse_block
from .stream import FapStream

#: Records parsed per internal block by the bulk reader.
_BLOCK = 8192
_READ_SIZE = 1 << 18
#: Longest line the streaming reader buffers (a valid record line is a few kB; comments may be longer).
MAX_LINE = 1 << 24


class BapFileError(UnsupportedError):
    """A version 3.x ASCII BAP file given to the FAP reader (D14.4), with its position."""

    def __init__(self, msg: str, source: str, line: int, col: int) -> None:
        super().__init__(msg)
        self.source, self.lineno, self.colno = source, line, col

    def location(self) -> str:
        return f"{self.source}:{self.lineno}:{self.colno}"


_ERRORS = {"utf-8": "surrogatepass"}


def _prepare(data: bytes) -> tuple[bytes, str]:
    """(bytes without BOM, codec) per D14.1."""
    if data.startswith(codecs.BOM_UTF8):
        data = data[3:]
    if data.isascii():
        return data, "utf-8"
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        return data, "latin-1"
    return data, "utf-8"


def _normalize(data: bytes) -> bytes:
    """LF line ends (CRLF and CR converted, D14.1), ending in LF."""
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    if data and not data.endswith(b"\n"):
        data += b"\n"
    return data


def _content_lines(data: bytes, lno0: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Content lines of LF-terminated ``data`` (D14.2: blank and ``#`` lines dropped).

    Returns (b, ends, lnos): the content lines' bytes as uint8 (each ending in LF; a view of ``data`` when
    nothing is dropped), (n,) end offsets (exclusive, after the LF) and (n,) line numbers (``lno0`` + 1-based).
    """
    b = np.frombuffer(data, np.uint8)
    if not b.size:
        z = np.zeros(0, np.int64)
        return b, z, z
    nl = np.flatnonzero(b == 10)
    ls = np.empty_like(nl)
    ls[0] = 0
    ls[1:] = nl[:-1] + 1
    head = b[np.minimum(ls, b.size - 1)]
    cand = (nl == ls) | (head == 32) | (head == 9) | (head == 35)
    lnos = np.arange(1, nl.size + 1, dtype=np.int64) + lno0
    if not cand.any():
        return b, nl + 1, lnos
    keep = np.ones(nl.size, bool)
    for i in np.flatnonzero(cand):
        t = data[ls[i]:nl[i]].strip(b" \t")
        keep[i] = bool(t) and not t.startswith(b"#")
    if keep.all():
        return b, nl + 1, lnos
    length = nl - ls + 1
    bc = b[np.repeat(keep, length)]
    return bc, np.cumsum(length[keep]), lnos[keep]


def _options(lenient: bool, range_check: str, v20_divisor: float) -> None:
    C.check_range_mode(range_check)
    if isinstance(v20_divisor, bool) or not isinstance(v20_divisor, (int, float, np.integer, np.floating)) \
            or not math.isfinite(v20_divisor) or v20_divisor <= 0:
        raise ValidationError(f"v20_divisor must be a finite number > 0, not {v20_divisor!r} (D14)")


# -------------------------------------------------------------------------------------------- header

class Header:
    """The parsed header line (D14.3): version (canonical text), name, fps, number_of_frames."""

    def __init__(self, ctx: Context, line: str, lno: int, v20_divisor: float) -> None:
        if line.startswith("\x1f\x8b") or "\x00" in line:  # not text: name what it is, never echo the bytes
            what = "gzip-compressed data (decompress it first)" if line.startswith("\x1f\x8b") else \
                "binary data (a NUL byte)"
            raise ParseError(f"{what}, not a text .fap file (D14)", source=ctx.source, line=lno, col=1)
        toks = [(m.start() + 1, m.group()) for m in TOKEN_RE.finditer(line)]
        self.line, self.lno = line, lno
        if len(toks) < 4:
            raise ctx.error(f"header has {len(toks)} token{'s' if len(toks) != 1 else ''}; expected at least 4: "
                            f"version name frame_rate number_of_frames (D14.3)", lno,
                            len(line.rstrip(" \t")) + 1, line)
        vcol, vtok = toks[0]
        self.version = self._version(ctx, vtok, lno, vcol)
        fcol, ftok = toks[-2]
        fps = float(ftok) if NUM_RE.match(ftok) else math.nan
        if not (math.isfinite(fps) and fps > 0):
            raise ctx.error(f"frame_rate {ftok!r} is not a finite number > 0 (header field 3 from the end is "
                            f"frame_rate, D14.3)", lno, fcol, line)
        ncol, ntok = toks[-1]
        if not ntok.isascii() or not ntok.isdigit():
            raise ctx.error(f"number_of_frames {ntok!r} is not an integer >= 0 (D14.3)", lno, ncol, line)
        self.fps, self.n_frames, self.count_col = fps, int(ntok), ncol
        self.name = " ".join(t for _, t in toks[1:-2])
        ctx.divisor = float(v20_divisor) if self.version == "2.0" else 1.0

    @staticmethod
    def _version(ctx: Context, tok: str, lno: int, col: int) -> str:
        try:
            v = Decimal(tok) if NUM_RE.match(tok) else None
        except InvalidOperation:  # pragma: no cover - NUM_RE admits only valid decimals
            v = None
        for known in ("2.0", "2.1", "2.2"):
            if v == Decimal(known):
                return known
        if v in (Decimal("3.1"), Decimal("3.2")):
            raise BapFileError(f"version {tok} is an ASCII BAP file (body animation), not a FAP file; "
                               f"mpeg4fa reads FAP files only (D14.4)", ctx.source, lno, col)
        ctx.warn(f"unknown version {tok!r}; read as 2.1 (D14.4)", lno, col)
        return "2.1"


# ------------------------------------------------------------------------------------------- lines

def _stream(header: Header, chunks: list[Chunk], ctx: Context) -> FapStream:
    if len(chunks) == 1:
        c = chunks[0]
    else:
        c = Chunk(*(np.concatenate([getattr(k, f) for k in chunks]) for f in
                    ("frames", "mask", "values", "viseme", "expression", "lines")))
    return FapStream(fps=header.fps, frame_numbers=c.frames, mask=c.mask, values=c.values, viseme=c.viseme,
                     expression=c.expression, name=header.name, version=header.version, source=ctx.source,
                     record_lines=c.lines, warnings=[])


def _chunk_warnings(ctx: Context) -> list[Diagnostic]:
    out = list(ctx.warnings) + ctx.ranges.flush()
    out.sort(key=lambda d: (d.line or 0, d.col or 0))
    ctx.warnings = []
    return out


def _count_warning(ctx: Context, header: Header, n_records: int) -> list[Diagnostic]:
    if header.n_frames == n_records:
        return []
    return [Diagnostic(
        f"header says {header.n_frames} frame{'s' if header.n_frames != 1 else ''} but the file has "
        f"{n_records} record{'s' if n_records != 1 else ''}; the records are used (D14.5)",
        ctx.source, header.lno, header.count_col, "warning", "D14.5")]


def _finish_warnings(ctx: Context, header: Header, n_records: int) -> list[Diagnostic]:
    out = _chunk_warnings(ctx) + _count_warning(ctx, header, n_records)
    out.sort(key=lambda d: (d.line or 0, d.col or 0))
    return out


def _truncated(ctx: Context, line: str, lno: int, n: int) -> None:
    msg = (f"record {n + 1}: the mask line has no value line (the file ends; truncated last record, "
           f"D14.10)")
    if not ctx.lenient:
        raise ctx.error(msg + "; --lenient drops it", lno, 1, line)
    ctx.warn(f"record {n + 1}: the mask line has no value line; the truncated last record was dropped "
             f"(lenient, D14.10)", lno, 1)


def _refuse_binary(head: bytes, source: str) -> None:
    """A gzip stream or a file with NUL bytes is not a text .fap: say what it is, never echo its bytes."""
    if head.startswith(b"\x1f\x8b"):
        raise ParseError("gzip-compressed data (decompress it first), not a text .fap file (D14)", source=source,
                         byte_offset=0)
    if b"\x00" in head:
        raise ParseError("binary data (a NUL byte), not a text .fap file (D14)", source=source,
                         byte_offset=head.index(b"\x00"))


def _no_header(ctx: Context) -> ParseError:
    return ParseError("the file has no header line (version name frame_rate number_of_frames, D14.3)",
                      source=ctx.source, line=1, col=1, snippet="")


def parse_fap(text: str | bytes, source: str = "<string>", *, lenient: bool = False,
              range_check: str = "default", v20_divisor: float = 1, _force_slow: bool = False) -> FapStream:
    """Parse .fap text (str, or bytes decoded per D14.1) into a :class:`FapStream`.

    ``lenient``: the recoverable cases of D14.10 become warnings (truncated last record dropped, extra value
    tokens ignored, a 69th mask token other than 0 ignored).  ``range_check``: D10 (``"default"``,
    ``"strict"``, ``"lenient"``).  ``v20_divisor``: divide the low-level values of version-2.0 files (D14;
    20 reproduces VREng).  Errors: :class:`ParseError` with ``source:line:col``; version 3.x:
    :class:`BapFileError` (an :class:`UnsupportedError`).  Warnings are in ``stream.warnings``.
    """
    _options(lenient, range_check, v20_divisor)
    if isinstance(text, (bytes, bytearray, memoryview)):
        _refuse_binary(bytes(text[:4096]), source)
        data, codec = _prepare(bytes(text))
    else:
        if text.startswith("\ufeff"):
            text = text[1:]
        data, codec = text.encode("utf-8", "surrogatepass"), "utf-8"
        _refuse_binary(data[:4096], source)
    ctx = Context(source, lenient=lenient, range_check=range_check, force_slow=_force_slow)
    b, ends, lnos = _content_lines(_normalize(data))
    if not lnos.size:
        raise _no_header(ctx)
    header = Header(ctx, _line(b, 0, ends, codec), int(lnos[0]), v20_divisor)
    n = (lnos.size - 1) // 2                         # complete records
    chunks = []
    for a in range(0, n, _BLOCK):
        lo, hi = 1 + 2 * a, 1 + 2 * min(a + _BLOCK, n)
        chunks.append(parse_block(ctx, b[ends[lo - 1]:ends[hi - 1]], lnos[lo:hi], codec))
    if (lnos.size - 1) % 2:           # checked after the complete records: errors come in file order
        _truncated(ctx, _line(b, lnos.size - 1, ends, codec), int(lnos[-1]), n)
    s = _stream(header, chunks or [Chunk.empty(0)], ctx)
    s.warnings = _finish_warnings(ctx, header, s.n_frames)
    hint = C.v20_hint(s, source, v20_divisor)
    if hint is not None:
        s.warnings.insert(0, hint)
    return s


def _line(b: np.ndarray, i: int, ends: np.ndarray, codec: str) -> str:
    """Content line ``i`` as text (without its LF)."""
    start = int(ends[i - 1]) if i else 0
    return bytes(b[start:int(ends[i]) - 1]).decode(codec, _ERRORS.get(codec, "strict"))


def _source_of(obj) -> str:
    if isinstance(obj, (str, os.PathLike)):
        return os.fspath(obj)
    return str(getattr(obj, "name", "<file>"))


def read_fap(path_or_file: str | os.PathLike | IO, *, lenient: bool = False, range_check: str = "default",
             v20_divisor: float = 1) -> FapStream:
    """Read a .fap file (path, or a binary/text file object) into a :class:`FapStream`; see
    :func:`parse_fap` for the options, errors and warnings.  A file that cannot be opened raises
    :class:`ParseError` naming it."""
    source = _source_of(path_or_file)
    if isinstance(path_or_file, (str, os.PathLike)):
        try:
            with open(path_or_file, "rb") as f:
                data: str | bytes = f.read()
        except OSError as exc:
            raise ParseError(f"cannot read: {exc.strerror or exc}", source=source) from None
    else:
        data = path_or_file.read()
    return parse_fap(data, source, lenient=lenient, range_check=range_check, v20_divisor=v20_divisor)


# --------------------------------------------------------------------------------------- streaming

def _detect_codec(f: IO[bytes]) -> str:
    """D14.1 for a file read in pieces: one pass with an incremental UTF-8 decoder (O(1) memory)."""
    dec = codecs.getincrementaldecoder("utf-8")()
    try:
        while True:
            block = f.read(_READ_SIZE)
            if not block:
                dec.decode(b"", final=True)
                break
            if not block.isascii() or dec.getstate()[0]:   # ASCII blocks need no check unless a sequence is open
                dec.decode(block)
    except UnicodeDecodeError:
        return "latin-1"
    finally:
        f.seek(0)
    return "utf-8"


def _pieces(f: IO[bytes], source: str) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The content lines of a binary file as :func:`_content_lines` triples, one per block read (complete
    lines only; LF, CRLF and CR ends, a CRLF split between two blocks included)."""
    lno = 0
    rest = b""
    first = True
    while True:
        block = f.read(_READ_SIZE)
        eof = not block
        data = rest + block
        if first and data.startswith(codecs.BOM_UTF8):
            data = data[3:]
        first = False
        hold = b""
        if not eof and data.endswith(b"\r"):
            data, hold = data[:-1], b"\r"            # may be the first half of a CRLF
        if b"\r" in data:
            data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
        if eof:
            data, rest = _normalize(data), b""
        else:
            cut = data.rfind(b"\n") + 1
            data, rest = data[:cut], data[cut:] + hold
            if len(rest) > MAX_LINE:
                at = lno + data.count(b"\n") + 1
                raise LimitError(f"line {at} is longer than {MAX_LINE} bytes (no line end found)",
                                 source=source, line=at, col=1)
        if data:
            b, ends, lnos = _content_lines(data, lno)
            lno += data.count(b"\n")
            if lnos.size:
                yield b, ends, lnos
        if eof:
            return


def iter_fap(path: str | os.PathLike | IO[bytes], chunk: int = 4096, *, lenient: bool = False,
             range_check: str = "default", v20_divisor: float = 1) -> Iterator[FapStream]:
    """Read a .fap file as FapStream chunks of at most ``chunk`` records, in O(chunk) memory.

    Every chunk carries the header fields; frame numbers, record lines and checks continue across chunks
    (a frame number that does not increase across a chunk boundary is an error like any other).  Each
    chunk's ``warnings`` hold the diagnostics found in it; the header-count warning (D14.5) comes with the
    last chunk.  A file without records yields one empty chunk.  ``path`` may be a seekable binary file.
    """
    _options(lenient, range_check, v20_divisor)
    if not isinstance(chunk, int) or chunk < 1:
        raise ValidationError(f"chunk must be an integer >= 1, not {chunk!r}")
    source = _source_of(path)
    own = isinstance(path, (str, os.PathLike))
    try:
        f = open(path, "rb") if own else path  # type: ignore[arg-type]
    except OSError as exc:
        raise ParseError(f"cannot read: {exc.strerror or exc}", source=source) from None
    try:
        if isinstance(f, io.TextIOBase):
            yield parse_fap(f.read(), source, lenient=lenient, range_check=range_check, v20_divisor=v20_divisor)
            return
        if hasattr(f, "peek"):                     # a buffered file or pipe: look without consuming
            _refuse_binary(f.peek(4096)[:4096], source)
        elif f.seekable():
            pos = f.tell()
            _refuse_binary(f.read(4096), source)
            f.seek(pos)
        codec = _detect_codec(f)
        ctx = Context(source, lenient=lenient, range_check=range_check)
        header: Header | None = None
        buf = bytearray()
        ends = np.zeros(0, np.int64)
        lnos = np.zeros(0, np.int64)
        n_records = 0
        pending: FapStream | None = None
        pieces = _pieces(f, source)
        eof = False
        while not eof:
            piece = next(pieces, None)
            if piece is None:
                eof = True
            else:
                pb, pe, pl = piece
                ends = np.concatenate((ends, pe + len(buf)))
                lnos = np.concatenate((lnos, pl))
                buf += pb.tobytes()
            if header is None:
                if not lnos.size:
                    if eof:
                        raise _no_header(ctx)
                    continue
                header = Header(ctx, bytes(buf[:ends[0] - 1]).decode(codec, _ERRORS.get(codec, "strict")),
                                int(lnos[0]), v20_divisor)
                del buf[:ends[0]]
                ends, lnos = ends[1:] - ends[0], lnos[1:]
            while lnos.size >= 2 * chunk or (eof and lnos.size >= 2):
                k = min(2 * chunk, lnos.size - lnos.size % 2)
                cut = int(ends[k - 1])
                block = np.frombuffer(bytes(buf[:cut]), np.uint8)
                c = parse_block(ctx, block, lnos[:k], codec)
                del buf[:cut]
                ends, lnos = ends[k:] - cut, lnos[k:]
                n_records += c.frames.size
                st = _stream(header, [c], ctx)
                st.warnings = _chunk_warnings(ctx)
                if n_records == c.frames.size:         # the first chunk: the D14 VREng hint, once
                    hint = C.v20_hint(st, source, v20_divisor)
                    if hint is not None:
                        st.warnings.insert(0, hint)
                if pending is not None:
                    yield pending
                pending = st
        if lnos.size:                              # a mask line without its value line
            _truncated(ctx, bytes(buf[:ends[0] - 1]).decode(codec, _ERRORS.get(codec, "strict")),
                       int(lnos[0]), n_records)
        assert header is not None
        if pending is None:
            pending = _stream(header, [Chunk.empty(0)], ctx)
        pending.warnings = pending.warnings + _chunk_warnings(ctx) + _count_warning(ctx, header, n_records)
        pending.warnings.sort(key=lambda d: (d.line or 0, d.col or 0))
        yield pending
    finally:
        if own:
            f.close()
