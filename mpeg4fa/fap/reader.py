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
import contextlib
import io
import itertools
import math
import os
import re
import tempfile
from collections.abc import Iterator
from decimal import Decimal, InvalidOperation
from typing import IO, Any

import numpy as np

from .. import options as _opts
from ..errors import Diagnostic, LimitError, ParseError, UnsupportedError, ValidationError
from . import checks as C
from ..limits import FAP_RECORD_BYTES, MAX_NUMBER_CHARS, Limits, default_limits, short_token
from ._records import NUM_RE, TOKEN_RE, Chunk, Context, parse_block
from .stream import FapStream

#: Records parsed per internal block by the bulk reader.
_BLOCK = 8192
_READ_SIZE = 1 << 18
#: Bytes of content lines parsed together by the vectorised path (bounds its temporaries, about 30x).
BLOCK_BYTES = 1 << 22
#: Longest line the reader buffers (a valid record line is a few kB; comments may be longer).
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
    # the first byte of each line that is not a space or tab (the LF of a blank line), vectorised: a flood
    # of blank or indented lines costs no Python loop per line (issue #29)
    nonws = (b != 32) & (b != 9)
    nxt = np.where(nonws, np.arange(b.size), b.size)
    nxt = np.minimum.accumulate(nxt[::-1])[::-1]
    first = nxt[ls]
    keep = (first < nl) & (b[np.minimum(first, b.size - 1)] != 35)
    if keep.all():
        return b, nl + 1, lnos
    length = nl - ls + 1
    bc = b[np.repeat(keep, length)]
    return bc, np.cumsum(length[keep]), lnos[keep]


def _options(lenient: bool, range_check: str, v20_divisor: float) -> None:
    C.check_range_mode(range_check)
    _opts.check("v20_divisor", v20_divisor)     # D14 (the table: mpeg4fa.options)


# -------------------------------------------------------------------------------------------- header

def _last_tokens(line: str) -> tuple[tuple[int, str], tuple[int, str]]:
    """The last and second-to-last tokens of ``line`` (at least 2) as (1-based column, text), found from the
    end without splitting the line."""
    out = []
    end = len(line.rstrip(" \t"))
    for _ in range(2):
        start = max(line.rfind(" ", 0, end), line.rfind("\t", 0, end)) + 1
        out.append((start + 1, line[start:end]))
        end = len(line[:start].rstrip(" \t"))
    return out[0], out[1]


_BLANKS = re.compile(r"[ \t]++")
#: smallest frame rate read (D14.3 asks for > 0; below this, time = frame / fps overflows for large frame
#: numbers and subnormal rates such as 1e-320 are refused, issue #29)
MIN_FPS = 1e-6


class Header:
    """The parsed header line (D14.3): version (canonical text), name, fps, number_of_frames."""

    def __init__(self, ctx: Context, line: str, lno: int, v20_divisor: float) -> None:
        if line.startswith("\x1f\x8b") or "\x00" in line:  # not text: name what it is, never echo the bytes
            what = "gzip-compressed data (decompress it first)" if line.startswith("\x1f\x8b") else \
                "binary data (a NUL byte)"
            raise ParseError(f"{what}, not a text .fap file (D14)", source=ctx.source, line=lno, col=1)
        self.line, self.lno = line, lno
        head = [(m.start() + 1, m.group()) for m in itertools.islice(TOKEN_RE.finditer(line), 4)]
        if len(head) < 4:
            raise ctx.error(f"header has {len(head)} token{'s' if len(head) != 1 else ''}; expected at least 4: "
                            f"version name frame_rate number_of_frames (D14.3)", lno,
                            len(line.rstrip(" \t")) + 1, line)
        vcol, vtok = head[0]
        self.version = self._version(ctx, vtok, lno, vcol)
        (ncol, ntok), (fcol, ftok) = _last_tokens(line)
        fps = float(ftok) if len(ftok) <= MAX_NUMBER_CHARS and NUM_RE.match(ftok) else math.nan
        if not (math.isfinite(fps) and fps >= MIN_FPS):
            why = "is not a finite number > 0" if not (math.isfinite(fps) and fps > 0) else \
                f"is below {MIN_FPS:g} fps (frame times would overflow; subnormal rates are refused)"
            raise ctx.error(f"frame_rate {short_token(ftok)!r} {why} (header field 3 from the end is "
                            f"frame_rate, D14.3)", lno, fcol, line)
        if not ntok.isascii() or not ntok.isdigit():
            raise ctx.error(f"number_of_frames {short_token(ntok)!r} is not an integer >= 0 (D14.3)", lno, ncol,
                            line)
        if len(ntok) > MAX_NUMBER_CHARS:
            raise LimitError(f"number_of_frames {short_token(ntok)!r} is longer than {MAX_NUMBER_CHARS} characters "
                             f"(the limit for a number)", source=ctx.source, line=lno, col=ncol, snippet=line)
        digits = ntok.lstrip("0") or "0"
        if len(digits) > 16 or int(digits) >= C.MAX_FRAME:       # no int() on a hostile digit run
            raise ctx.error(f"number_of_frames {short_token(ntok)} is too large (limit 2**53, D14.3)", lno, ncol,
                            line)
        self.fps, self.n_frames, self.count_col = fps, int(digits), ncol
        name = line[vcol - 1 + len(vtok):fcol - 1].strip(" \t")
        self.name = _BLANKS.sub(" ", name)
        ctx.divisor = float(v20_divisor) if self.version == "2.0" else 1.0

    @staticmethod
    def _version(ctx: Context, tok: str, lno: int, col: int) -> str:
        try:
            v = Decimal(tok) if len(tok) <= MAX_NUMBER_CHARS and NUM_RE.match(tok) else None
        except InvalidOperation:  # pragma: no cover - NUM_RE admits only valid decimals
            v = None
        for known in ("2.0", "2.1", "2.2"):
            if v == Decimal(known):
                return known
        if v in (Decimal("3.1"), Decimal("3.2")):
            raise BapFileError(f"version {short_token(tok)} is an ASCII BAP file (body animation), not a FAP file; "
                               f"mpeg4fa reads FAP files only (D14.4)", ctx.source, lno, col)
        ctx.warn(f"unknown version {short_token(tok)!r}; read as 2.1 (D14.4)", lno, col)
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
    out = list(ctx.warnings) + (ctx.ranges.flush() if ctx.ranges is not None else [])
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
              range_check: str = "default", v20_divisor: float = 1, limits: Limits | None = None,
              _force_slow: bool = False) -> FapStream:
    """Parse .fap text (str, or bytes decoded per D14.1) into a :class:`FapStream`.

    ``lenient``: the recoverable cases of D14.10 become warnings (truncated last record dropped, extra value
    tokens ignored, a 69th mask token other than 0 ignored).  ``range_check``: D10 (``"default"``,
    ``"strict"``, ``"lenient"``).  ``v20_divisor``: divide the low-level values of version-2.0 files (D14;
    20 reproduces VREng).  ``limits``: :class:`~mpeg4fa.limits.Limits` (default: the process default); the
    records must fit ``limits.memory_budget`` and no line may be longer than :data:`MAX_LINE` bytes
    (:class:`~mpeg4fa.errors.LimitError`).  Errors: :class:`ParseError` with ``source:line:col``; version
    3.x: :class:`BapFileError` (an :class:`UnsupportedError`).  Warnings are in ``stream.warnings``.
    """
    _options(lenient, range_check, v20_divisor)
    if isinstance(text, (bytes, bytearray, memoryview)):
        data = bytes(text)
        codec = _prepare(data)[1]
    else:
        data, codec = text.encode("utf-8", "surrogatepass"), "utf-8"
    _refuse_binary(data[:4096], source)
    ctx = Context(source, lenient=lenient, range_check=range_check, force_slow=_force_slow)
    return _read_all(io.BytesIO(data), codec, ctx, v20_divisor, limits or default_limits())


def _read_all(f: IO[bytes], codec: str, ctx: Context, v20_divisor: float, limits: Limits) -> FapStream:
    """The whole stream from a binary file read in pieces: memory is the records (checked against the
    budget as they come) plus O(piece) for the text."""
    rd = _Reading(f, codec, ctx, v20_divisor, _BLOCK)
    chunks = []
    n = 0
    for c in rd.chunks():
        chunks.append(c)
        n += c.frames.size
        if n * FAP_RECORD_BYTES > limits.memory_budget:
            line = int(c.lines[-1])
            raise LimitError(f"the stream has more than {n} records; they need about {n * FAP_RECORD_BYTES} "
                             f"bytes, more than the memory budget of {limits.memory_budget} bytes "
                             f"(Limits.memory_budget, MPEG4FA_MEMORY_BUDGET; iter_fap reads it in chunks)",
                             source=ctx.source, line=line, col=1)
    assert rd.header is not None
    s = _stream(rd.header, chunks or [Chunk.empty(0)], ctx)
    s.warnings = _finish_warnings(ctx, rd.header, s.n_frames)
    hint = C.v20_hint(s, ctx.source, v20_divisor)
    if hint is not None:
        s.warnings.insert(0, hint)
    return s


def _source_of(obj) -> str:
    if isinstance(obj, (str, os.PathLike)):
        return os.fspath(obj)
    return str(getattr(obj, "name", "<file>"))


def read_fap(path_or_file: str | os.PathLike | IO, *, lenient: bool = False, range_check: str = "default",
             v20_divisor: float = 1, limits: Limits | None = None) -> FapStream:
    """Read a .fap file (path, or a binary/text file object; pipes and other unseekable inputs too) into a
    :class:`FapStream`; see :func:`parse_fap` for the options, errors and warnings.  The file is read in
    pieces (memory: the records, within ``limits.memory_budget``).  A file that cannot be opened raises
    :class:`ParseError` naming it."""
    _options(lenient, range_check, v20_divisor)
    source = _source_of(path_or_file)
    with _binary_input(path_or_file, source) as (f, codec):
        ctx = Context(source, lenient=lenient, range_check=range_check)
        return _read_all(f, codec, ctx, v20_divisor, limits or default_limits())


# --------------------------------------------------------------------------------------- streaming

def _read(f: IO, n: int, source: str):
    try:
        return f.read(n)
    except OSError as exc:
        raise ParseError(f"cannot read: {exc.strerror or exc}", source=source) from None


def _seekable(f: IO) -> bool:
    try:
        return bool(f.seekable())
    except (AttributeError, OSError, ValueError):
        return False


#: bytes of a piped input kept in memory before the spool becomes a temporary file
_SPOOL_MEMORY = 1 << 20


@contextlib.contextmanager
def _binary_input(obj: str | os.PathLike | IO, source: str) -> Iterator[tuple[IO[bytes], str]]:
    """(seekable binary file at the start of the data, codec per D14.1) for a path or a file object.

    Pipes, sockets and other unseekable inputs (``mpeg4fa decode <(cat x.fap)``) and text-mode file objects
    are first copied to an anonymous temporary file, piece by piece (O(piece) memory; the first
    ``_SPOOL_MEMORY`` bytes stay in memory, so a small piped input costs no file); the codec needs one pass over
    the data (D14.1) before the records are read."""
    with contextlib.ExitStack() as stack:
        f: Any            # the binary file read: the path's, the caller's object, or a spool of it
        if isinstance(obj, (str, os.PathLike)):
            try:
                f = stack.enter_context(open(obj, "rb"))
            except OSError as exc:
                raise ParseError(f"cannot read: {exc.strerror or exc}", source=source) from None
        else:
            f = obj
        text = isinstance(f, io.TextIOBase)
        if text or not _seekable(f):
            spool = stack.enter_context(tempfile.SpooledTemporaryFile(max_size=_SPOOL_MEMORY))
            run, lno = 0, 1                    # bytes since the last line end: a hostile endless line is
            while True:                        # refused while copying, not after
                block = _read(f, _READ_SIZE, source)
                if not block:
                    break
                if isinstance(block, str):
                    text = True
                    block = block.encode("utf-8", "surrogatepass")
                cut = max(block.rfind(b"\n"), block.rfind(b"\r"))
                run = run + len(block) if cut < 0 else len(block) - cut - 1
                lno += block.count(b"\n")
                if run > MAX_LINE:
                    raise LimitError(f"line {lno} is longer than {MAX_LINE} bytes (MAX_LINE; no .fap line needs "
                                     f"that)", source=source, line=lno, col=1)
                spool.write(block)
            spool.seek(0)
            f = spool
        start = f.tell()
        _refuse_binary(f.read(4096), source)      # gzip or NUL bytes: named, never parsed as text
        f.seek(start)
        yield f, "utf-8" if text else _detect_codec(f, source)


def _detect_codec(f: IO[bytes], source: str = "<file>") -> str:
    """D14.1 for a file read in pieces: one pass with an incremental UTF-8 decoder (O(1) memory); the file
    is put back where it was."""
    start = f.tell()
    dec = codecs.getincrementaldecoder("utf-8")()
    try:
        while True:
            block = _read(f, _READ_SIZE, source)
            if not block:
                dec.decode(b"", final=True)
                break
            if not block.isascii() or dec.getstate()[0]:   # ASCII blocks need no check unless a sequence is open
                dec.decode(block)
    except UnicodeDecodeError:
        return "latin-1"
    finally:
        f.seek(start)
    return "utf-8"


def _pieces(f: IO[bytes], source: str) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The content lines of a binary file as :func:`_content_lines` triples, one per block read (complete
    lines only; LF, CRLF and CR ends, a CRLF split between two blocks included)."""
    lno = 0
    rest = b""
    first = True
    pending: list[bytes] = []                      # blocks inside one long line: joined once (linear time)
    pending_len = 0
    while True:
        block = _read(f, _READ_SIZE, source)
        eof = not block
        if not eof and b"\n" not in block and b"\r" not in block:
            pending.append(block)
            pending_len += len(block)
            if len(rest) + pending_len > MAX_LINE:
                raise LimitError(f"line {lno + 1} is longer than {MAX_LINE} bytes (MAX_LINE; no .fap line needs "
                                 f"that)", source=source, line=lno + 1, col=1)
            continue
        data = rest + b"".join(pending) + block if pending else rest + block
        pending, pending_len = [], 0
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
        if len(rest) > MAX_LINE or data.find(b"\n") > MAX_LINE:   # only the first line can span pieces
            at = lno + (data.count(b"\n") + 1 if len(rest) > MAX_LINE else 1)
            raise LimitError(f"line {at} is longer than {MAX_LINE} bytes (MAX_LINE; no .fap line needs that)",
                             source=source, line=at, col=1)
        if data:
            b, ends, lnos = _content_lines(data, lno)
            lno += data.count(b"\n")
            if lnos.size:
                yield b, ends, lnos
        if eof:
            return


class _Reading:
    """One pass over a .fap file: the header, then the records in chunks of at most ``chunk`` records
    (each parsed in blocks of at most :data:`BLOCK_BYTES` bytes, so the vectorised path's temporaries stay
    small whatever the lines hold)."""

    def __init__(self, f: IO[bytes], codec: str, ctx: Context, v20_divisor: float, chunk: int) -> None:
        self.f, self.codec, self.ctx, self.v20_divisor, self.chunk = f, codec, ctx, v20_divisor, chunk
        self.header: Header | None = None
        self.n_records = 0

    def _text(self, raw: bytes) -> str:
        return raw.decode(self.codec, _ERRORS.get(self.codec, "strict"))

    def chunks(self) -> Iterator[Chunk]:
        ctx, chunk = self.ctx, self.chunk
        buf = bytearray()
        ends = np.zeros(0, np.int64)
        lnos = np.zeros(0, np.int64)
        pieces = _pieces(self.f, ctx.source)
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
            if self.header is None:
                if not lnos.size:
                    if eof:
                        raise _no_header(ctx)
                    continue
                self.header = Header(ctx, self._text(bytes(buf[:ends[0] - 1])), int(lnos[0]), self.v20_divisor)
                del buf[:ends[0]]
                ends, lnos = ends[1:] - ends[0], lnos[1:]
            while lnos.size >= 2 * chunk or (eof and lnos.size >= 2):
                k = min(2 * chunk, lnos.size - lnos.size % 2)
                cut = int(ends[k - 1])
                c = self._parse(np.frombuffer(bytes(buf[:cut]), np.uint8), ends[:k], lnos[:k])
                del buf[:cut]
                ends, lnos = ends[k:] - cut, lnos[k:]
                self.n_records += c.frames.size
                yield c
        if lnos.size:                              # a mask line without its value line
            _truncated(ctx, self._text(bytes(buf[:ends[0] - 1])), int(lnos[0]), self.n_records)

    def _parse(self, block: np.ndarray, ends: np.ndarray, lnos: np.ndarray) -> Chunk:
        rec_end = ends[1::2]
        parts = []
        r, n, at = 0, rec_end.size, 0
        while r < n:
            hi = max(r + 1, int(np.searchsorted(rec_end, at + BLOCK_BYTES, side="right")))
            end = int(rec_end[hi - 1])
            parts.append(parse_block(self.ctx, block[at:end], lnos[2 * r:2 * hi], self.codec))
            r, at = hi, end
        if len(parts) == 1:
            return parts[0]
        return Chunk(*(np.concatenate([getattr(k, f) for k in parts]) for f in
                       ("frames", "mask", "values", "viseme", "expression", "lines")))


def iter_fap(path: str | os.PathLike | IO[bytes], chunk: int = 4096, *, lenient: bool = False,
             range_check: str = "default", v20_divisor: float = 1) -> Iterator[FapStream]:
    """Read a .fap file as FapStream chunks of at most ``chunk`` records, in O(chunk) memory.

    Every chunk carries the header fields; frame numbers, record lines and checks continue across chunks
    (a frame number that does not increase across a chunk boundary is an error like any other).  Each
    chunk's ``warnings`` hold the diagnostics found in it; the header-count warning (D14.5) comes with the
    last chunk.  A file without records yields one empty chunk.  ``path`` may be a path or a binary or text
    file object, seekable or not (a pipe is first copied to a temporary file: D14.1 needs a pass over the
    bytes before the first record can be decoded).
    """
    _options(lenient, range_check, v20_divisor)
    if not isinstance(chunk, int) or chunk < 1:
        raise ValidationError(f"chunk must be an integer >= 1, not {chunk!r}")
    source = _source_of(path)
    with _binary_input(path, source) as (f, codec):
        ctx = Context(source, lenient=lenient, range_check=range_check)
        rd = _Reading(f, codec, ctx, v20_divisor, chunk)
        pending: FapStream | None = None
        first = True
        for c in rd.chunks():
            assert rd.header is not None
            st = _stream(rd.header, [c], ctx)
            st.warnings = _chunk_warnings(ctx)
            if first:                                  # the D14 VREng hint, once, with the first chunk
                first = False
                hint = C.v20_hint(st, source, v20_divisor)
                if hint is not None:
                    st.warnings.insert(0, hint)
            if pending is not None:
                yield pending
            pending = st
        header = rd.header
        assert header is not None
        if pending is None:
            pending = _stream(header, [Chunk.empty(0)], ctx)
        pending.warnings = pending.warnings + _chunk_warnings(ctx) + _count_warning(ctx, header, rd.n_records)
        pending.warnings.sort(key=lambda d: (d.line or 0, d.col or 0))
        yield pending
