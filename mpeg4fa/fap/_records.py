"""Record parsing for ASCII .fap files (DECISIONS.md D14 points 6–10, D10 checks): a vectorised fast path
and a per-token reference path that gives exact ``file:line:col`` positions.

:func:`parse_block` takes one block of records — the bytes of its content lines (mask, value, mask,
value...) and their line numbers — and returns a :class:`Chunk`.  The fast path (:func:`fast_block`) groups
the mask lines by their text, tokenizes all value lines at once with numpy (:func:`_tokenize`) and converts
each run of records with the same mask in bulk; it returns ``None`` as soon as it sees anything unusual (a
bad token, a count mismatch, a value that breaks a D10 rule, a lenient event).  The reference path
(:func:`slow_chunk`) then runs on the same block: it raises the first problem in file order, or produces the
same result.  Neither changes the shared :class:`Context` unless it succeeds.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import Diagnostic, LimitError, ParseError
from ..limits import MAX_NUMBER_CHARS, short_token
from . import checks as C

#: A number token (D14.7): integer or decimal, optional sign and exponent.
NUM_RE = re.compile(r"[+-]?(?:[0-9]++(?:\.[0-9]*+)?|\.[0-9]++)(?:[eE][+-]?[0-9]++)?\Z")  # possessive: linear (#29)
TOKEN_RE = re.compile(r"[^ \t]+")
_NONFINITE = {"nan", "inf", "infinity"}

_POW10_F = np.array([10.0 ** k for k in range(23)], np.float64)


@dataclass
class MaskInfo:
    """A parsed, clean mask line.  ``low_cols``: (n_low,) columns (FAP-1) of the masked FAPs 3..68;
    ``n_std``: values after the frame number with FAP 1 as 4 values; ``n_alt``: with FAP 1 as one value
    (Greta, D14.7), or -1 when FAP 1 is not masked."""

    mask: np.ndarray
    low_cols: np.ndarray
    fap1: bool
    fap2: bool
    n_std: int
    n_alt: int

    @classmethod
    def from_mask(cls, mask: np.ndarray) -> MaskInfo:
        fap1, fap2 = bool(mask[0]), bool(mask[1])
        low = np.flatnonzero(mask[2:]) + 2
        n_std = 4 * fap1 + 6 * fap2 + int(low.size)
        return cls(mask, low, fap1, fap2, n_std, n_std - 3 if fap1 else -1)

    def need_text(self) -> str:
        parts = (["4 for FAP 1"] if self.fap1 else []) + (["6 for FAP 2"] if self.fap2 else [])
        parts.append(f"{self.low_cols.size} low-level FAP{'s' if self.low_cols.size != 1 else ''}")
        s = f"{self.n_std} ({' + '.join(parts)})"
        if self.fap1:
            s += f" or {self.n_alt} (FAP 1 as a single viseme number, D14.7)"
        return s


@dataclass
class Chunk:
    """Parsed records: frames (n,) int64, mask (n, 68) bool, values (n, 68) float32, viseme (n, 4) int16,
    expression (n, 6) int16, lines (n,) int32 (value-line numbers)."""

    frames: np.ndarray
    mask: np.ndarray
    values: np.ndarray
    viseme: np.ndarray
    expression: np.ndarray
    lines: np.ndarray

    @classmethod
    def empty(cls, n: int = 0) -> Chunk:
        return cls(np.zeros(n, np.int64), np.zeros((n, 68), bool), np.zeros((n, 68), np.float32),
                   np.zeros((n, 4), np.int16), np.zeros((n, 6), np.int16), np.zeros(n, np.int32))


@dataclass
class Context:
    """Reader state shared by the chunks of one file."""

    source: str
    lenient: bool = False
    range_check: str = "default"
    divisor: float = 1.0                     # v20_divisor when the file is version 2.0, else 1 (D14.4)
    prev_frame: int = -1
    prev_line: int = 0
    warnings: list[Diagnostic] = field(default_factory=list)
    ranges: C.RangeWarnings | None = None
    mask_cache: dict[bytes, MaskInfo] = field(default_factory=dict)
    force_slow: bool = False

    def __post_init__(self) -> None:
        if self.ranges is None:
            self.ranges = C.RangeWarnings(self.source)

    def error(self, msg: str, line: int, col: int, text: str) -> ParseError:
        return ParseError(msg, source=self.source, line=line, col=col, snippet=text)

    def warn(self, msg: str, line: int, col: int, code: str = "D14") -> None:
        self.warnings.append(Diagnostic(msg, self.source, line, col, "warning", code))


# --------------------------------------------------------------------------------------------- masks

def clean_mask(line: str) -> MaskInfo | None:
    """MaskInfo for a mask line that needs no message (68 tokens 0/1, or 69 with a trailing 0), else None."""
    if line.strip("01 \t"):
        return None
    toks = line.split(None, 69)                  # at most 70 pieces: a huge line costs no token list
    n = len(toks)
    if n != 68 and not (n == 69 and toks[68] == "0"):
        return None
    if any(len(t) != 1 for t in toks):
        return None
    return MaskInfo.from_mask(np.array(toks[:68]) == "1")


def parse_mask(ctx: Context, line: str, lno: int) -> MaskInfo:
    """The mask line ``line`` (D14.6), raising positioned errors; lenient mode warns about a 69th token other
    than 0 and ignores it (D14.10)."""
    toks, total = line_tokens(line, 70)
    for k, (col, t) in enumerate(toks[:68]):
        if t not in ("0", "1"):
            raise ctx.error(f"mask token {k + 1} (FAP {k + 1}) is {short_token(t)!r}; expected 0 or 1", lno, col,
                            line)
    if len(toks) < 68:
        raise ctx.error(f"mask line has {len(toks)} token{'s' if len(toks) != 1 else ''}; expected 68 "
                        f"(one 0/1 per FAP 1..68, D14.6)", lno, len(line.rstrip(" \t")) + 1, line)
    if len(toks) > 69:
        raise ctx.error(f"mask line has {total} tokens; expected 68 (or 69 with a trailing 0, D14.6)",
                        lno, toks[69][0], line)
    if len(toks) == 69 and toks[68][1] != "0":
        col, t = toks[68]
        if not ctx.lenient:
            raise ctx.error(f"mask token 69 is {short_token(t)!r}; only a trailing 0 is accepted after the 68 FAP tokens "
                            f"(D14.6; --lenient ignores it)", lno, col, line)
        ctx.warn(f"mask token 69 is {short_token(t)!r}; ignored (lenient, D14.10)", lno, col)
    return MaskInfo.from_mask(np.array([t for _, t in toks[:68]]) == "1")


# ----------------------------------------------------------------------------------- reference path

def line_tokens(line: str, cap: int) -> tuple[list[tuple[int, str]], int]:
    """The first ``cap`` tokens of ``line`` as (1-based column, text), and the number of tokens in all (counted
    without a list when there are more: a hostile line of 10**7 tokens costs no token objects)."""
    toks = [(m.start() + 1, m.group()) for m in itertools.islice(TOKEN_RE.finditer(line), cap)]
    if len(toks) < cap:
        return toks, len(toks)
    b = np.frombuffer(line.encode("utf-8", "surrogatepass"), np.uint8)
    sep = (b == 32) | (b == 9)
    return toks, int(np.count_nonzero(sep[:-1] & ~sep[1:])) + int(not sep[0])


def _number(ctx: Context, tok: str, what: str, lno: int, col: int, line: str) -> float:
    if len(tok) > MAX_NUMBER_CHARS:
        raise LimitError(f"{what} value {short_token(tok)!r} is longer than {MAX_NUMBER_CHARS} characters (the "
                         f"limit for a number)", source=ctx.source, line=lno, col=col, snippet=line)
    if not NUM_RE.match(tok):
        if tok.lstrip("+-").lower() in _NONFINITE:
            raise ctx.error(f"{what} value {tok!r} is not a finite number", lno, col, line)
        raise ctx.error(f"{what} value {short_token(tok)!r} is not a number", lno, col, line)
    v = float(tok)
    if not math.isfinite(v):
        raise ctx.error(f"{what} value {short_token(tok)!r} is not a finite number", lno, col, line)
    return v


def slow_chunk(ctx: Context, ml: list[str], mlno: list[int], vl: list[str], vlno: list[int]) -> Chunk:
    """Reference parser for one chunk of records: exact positions, lenient handling, D10 checks."""
    n = len(vl)
    out = Chunk.empty(n)
    prev, prev_line = ctx.prev_frame, ctx.prev_line
    warnings: list[Diagnostic] = []
    saved = ctx.warnings
    ctx.warnings = warnings
    ranges = C.RangeWarnings(ctx.source)
    try:
        for i in range(n):
            info = parse_mask(ctx, ml[i], mlno[i])
            line, lno = vl[i], vlno[i]
            toks, k = line_tokens(line, info.n_std + 2)
            fcol, ftok = toks[0]
            fv = _number(ctx, ftok, "frame number", lno, fcol, line)
            if fv < 0 or math.copysign(1.0, fv) < 0 or not fv.is_integer():
                raise ctx.error(f"frame number {short_token(ftok)!r} is not a non-negative integer (D14.7)", lno,
                                fcol, line)
            if fv >= C.MAX_FRAME:
                raise ctx.error(f"frame number {short_token(ftok)} is too large (limit 2**53)", lno, fcol, line)
            frame = int(fv)
            if frame <= prev:
                where = f"line {prev_line}" if prev_line else "the previous record"
                raise ctx.error(f"frame number {frame} does not increase: the previous record ({where}) has "
                                f"frame {prev} (frame numbers must increase strictly, D6/D14.8)", lno, fcol, line)
            rest = toks[1:]
            k -= 1
            single = False
            if k == info.n_std:
                pass
            elif info.fap1 and k == info.n_alt:
                single = True
            elif k > info.n_std and ctx.lenient:
                ctx.warn(f"value line has {k - info.n_std} extra token{'s' if k - info.n_std > 1 else ''} after "
                         f"the {info.n_std} values the mask (line {mlno[i]}) needs; ignored (lenient, D14.10)",
                         lno, rest[info.n_std][0])
                rest = rest[:info.n_std]
            else:
                col = rest[info.n_std][0] if k > info.n_std else len(line.rstrip(" \t")) + 1
                raise ctx.error(f"value line has {k} value{'s' if k != 1 else ''} after the frame number; the "
                                f"mask (line {mlno[i]}) needs {info.need_text()}", lno, col, line)
            pos = 0
            if info.fap1:
                fields = C.VISEME_FIELDS[:1] if single else C.VISEME_FIELDS
                for j, (name, lo, hi) in enumerate(fields):
                    col, t = rest[pos + j]
                    v = _number(ctx, t, name, lno, col, line)
                    msg = C.field_message(name, lo, hi, v)
                    if msg:
                        raise ctx.error(msg, lno, col, line)
                    out.viseme[i, j] = int(v)
                if single:
                    out.viseme[i, 1:] = (0, 63, 0)
                pos += len(fields)
            if info.fap2:
                for j, (name, lo, hi) in enumerate(C.EXPRESSION_FIELDS):
                    col, t = rest[pos + j]
                    v = _number(ctx, t, name, lno, col, line)
                    msg = C.field_message(name, lo, hi, v)
                    if msg:
                        raise ctx.error(msg, lno, col, line)
                    out.expression[i, j] = int(v)
                pos += 6
            for j, c in enumerate(info.low_cols):
                fap_id = int(c) + 1
                col, t = rest[pos + j]
                label = C.fap_label(fap_id)
                v = _number(ctx, t, label, lno, col, line)
                if ctx.divisor != 1:
                    v = v / ctx.divisor
                with np.errstate(over="ignore"):
                    v32 = np.float32(v)
                if not np.isfinite(v32):
                    raise ctx.error(f"{label} value {short_token(t)!r} is outside the float32 range", lno, col, line)
                r = C.range_message(fap_id, float(v32), ctx.range_check)
                if r is not None:
                    sev, msg = r
                    if sev == "error":
                        raise ctx.error(msg, lno, col, line)
                    ranges.add(fap_id, msg, lno, col, frame)
                out.values[i, c] = v32
            out.mask[i] = info.mask
            out.frames[i] = frame
            out.lines[i] = lno
            prev, prev_line = frame, lno
    finally:
        ctx.warnings = saved
    ctx.warnings.extend(warnings)
    _merge_ranges(ctx, ranges)
    ctx.prev_frame, ctx.prev_line = prev, prev_line
    return out


def _merge_ranges(ctx: Context, ranges: C.RangeWarnings) -> None:
    assert ctx.ranges is not None
    ranges.merge_into(ctx.ranges)


# ---------------------------------------------------------------------------------------- fast path

#: longest content line the vectorised path takes (a valid value line has at most 77 numbers)
FAST_LINE = 1 << 16
_MAX_SIMPLE = 16          # longest token (after its sign) converted without float(): 15 digits and a dot


def _tokenize(b: np.ndarray):
    """Vectorised tokenizer for a block of ASCII lines (each ending in LF).

    Returns (starts, ends, counts, first, values, complex): token byte ranges, tokens per line, index of
    each line's first token, the float64 value of every *simple* token (optional sign, at most 15 digits
    and one dot; exact, as ``float()`` gives: an integer mantissa < 2**53 divided by an exact power of ten)
    and a mask of the tokens that need ``float()`` (exponents, long or malformed tokens).

    Simple tokens are grouped by length and converted column by column (Horner), so the work is
    proportional to the token bytes, not to every byte of the block.
    """
    sep = (b == 32) | (b == 9) | (b == 10)
    pad = np.empty(sep.size + 1, bool)
    pad[0] = True
    pad[1:] = sep
    edges = np.flatnonzero(pad[1:] != pad[:-1])     # alternating token starts and ends (b ends with LF)
    starts, ends = edges[0::2], edges[1::2]
    nl = np.flatnonzero(b == 10)
    cum = np.searchsorted(starts, nl)                # tokens that start before each LF
    counts = np.diff(cum, prepend=0)
    first = cum - counts
    ntok = starts.size
    head = b[starts]
    neg = head == 45
    ds = starts + (neg | (head == 43))
    lens = ends - ds
    vals = np.zeros(ntok, np.float64)
    cplx = (lens < 1) | (lens > _MAX_SIMPLE)
    dots = bool((b == 46).any())
    u48 = np.uint8(48)
    for L in np.flatnonzero(np.bincount(lens[~cplx], minlength=1)):
        idx = np.flatnonzero(lens == L)
        base = ds[idx]
        c = b[base]
        if not dots:                                 # plain integers
            d = c - u48                              # uint8: non-digits wrap to > 9
            bad = d > 9
            v = d.astype(np.float64)
            for k in range(1, L):
                d = b[base + k] - u48
                bad |= d > 9
                v = v * 10.0 + d                     # exact: an integer below 10**15 < 2**53
            ok = ~bad if L <= 15 else np.zeros(idx.size, bool)
        else:                                        # digits with at most one dot, anywhere
            isdot = c == 46
            d = c - u48
            bad = (d > 9) & ~isdot
            ndot = isdot.astype(np.int64)
            j = np.where(isdot, 0, L)
            v = np.where(isdot, 0, d).astype(np.float64)
            for k in range(1, L):
                c = b[base + k]
                isdot = c == 46
                d = c - u48
                bad |= (d > 9) & ~isdot
                ndot += isdot
                j[isdot] = k
                v = np.where(isdot, v, v * 10.0 + d)
            ok = ~bad & (ndot <= 1) & (L - ndot >= 1) & (L - ndot <= 15)
            v /= _POW10_F[np.where(j < L, L - 1 - j, 0)]
        vals[idx] = v
        if not ok.all():
            cplx[idx[~ok]] = True
    vals[neg] = -vals[neg]
    return starts, ends, counts, first, vals, cplx


def _mask_ids(ctx: Context, b: np.ndarray, ls: np.ndarray, le: np.ndarray) -> tuple[list[MaskInfo], np.ndarray] | None:
    """Group the mask lines (byte ranges ``ls``..``le`` of ``b``) by their text and parse each distinct one
    once; None when one is not clean (the reference path will report it)."""
    raw = b.tobytes()
    infos: list[MaskInfo] = []
    index: dict[bytes, int] = {}
    ids = []
    prev, prev_id = b"", -1
    for s, e in zip(ls.tolist(), le.tolist()):
        line = raw[s:e]
        if line != prev:
            k = index.get(line)
            if k is None:
                info = ctx.mask_cache.get(line)
                if info is None:
                    info = clean_mask(line.decode("latin-1"))
                    if info is None:
                        return None
                    if len(ctx.mask_cache) < 4096:
                        ctx.mask_cache[line] = info
                k = index[line] = len(infos)
                infos.append(info)
            prev, prev_id = line, k
        ids.append(prev_id)
    return infos, np.array(ids, np.int64)


def fast_block(ctx: Context, b: np.ndarray, lnos: np.ndarray) -> Chunk | None:
    """Vectorised parse of a block of records, or None when the reference path must run.

    ``b``: uint8 bytes of 2n content lines (mask, value, mask, value...), each ending in LF, no CR;
    ``lnos``: (2n,) their line numbers.  Mask lines are grouped by their bytes and parsed once per distinct
    text; the value lines are tokenized together (:func:`_tokenize`).
    """
    n = lnos.size // 2
    if n == 0:
        return Chunk.empty(0)
    if ctx.force_slow:
        return None
    nl = np.flatnonzero(b == 10)
    ls = np.empty_like(nl)
    ls[0] = 0
    ls[1:] = nl[:-1] + 1
    if int((nl - ls).max()) > FAST_LINE:        # a line no valid record has: the reference path, whose
        return None                            # memory does not grow with the line's token count
    grouped = _mask_ids(ctx, b, ls[0::2], nl[0::2])
    if grouped is None:
        return None
    infos, ids = grouped
    vbytes = np.repeat(np.tile(np.array([False, True]), n), nl - ls + 1)
    vb = b[vbytes]
    starts, ends, counts, vfirst, vals, cplx = _tokenize(vb)
    if starts.size and int((ends - starts).max()) > MAX_NUMBER_CHARS:
        return None
    for k in np.flatnonzero(cplx):
        raw = bytes(vb[starts[k]:ends[k]])
        if not raw.isascii():
            return None
        t = raw.decode("ascii")
        if not NUM_RE.match(t):
            return None
        v = float(t)
        if not math.isfinite(v):
            return None
        vals[k] = v
    vcounts = counts - 1
    vlno = lnos[1::2]
    n_std = np.array([x.n_std for x in infos])[ids]
    n_alt = np.array([x.n_alt for x in infos])[ids]
    std = vcounts == n_std
    alt = (vcounts == n_alt) & ~std
    if not (std | alt).all():
        return None
    fv = vals[vfirst]
    if not ((fv >= 0) & ~np.signbit(fv) & (fv == np.floor(fv)) & (fv < C.MAX_FRAME)).all():
        return None
    frames = fv.astype(np.int64)
    if frames[0] <= ctx.prev_frame or (n > 1 and not (np.diff(frames) > 0).all()):
        return None
    out = Chunk.empty(n)
    out.frames = frames
    out.lines = vlno.astype(np.int32)
    key = ids * 2 + alt
    if (key == key[0]).all():
        groups = [np.arange(n)]
    else:
        order = np.argsort(key, kind="stable")
        groups = np.split(order, np.flatnonzero(np.diff(key[order])) + 1)
    low_first = np.zeros(n, np.int64)   # token offset (after the frame number) of the first low-level value
    for grp in groups:
        info = infos[int(ids[grp[0]])]
        single = bool(alt[grp[0]])
        base = vfirst[grp] + 1
        pos = 0
        out.mask[grp] = info.mask
        if info.fap1:
            nv = 1 if single else 4
            v = vals[base[:, None] + np.arange(nv)]
            if not ((v == np.floor(v)) & (v >= C.VISEME_LO[:nv]) & (v <= C.VISEME_HI[:nv])).all():
                return None
            out.viseme[grp, :nv] = v
            if single:
                out.viseme[grp, 1:] = (0, 63, 0)
            pos = nv
        if info.fap2:
            v = vals[base[:, None] + pos + np.arange(6)]
            if not ((v == np.floor(v)) & (v >= C.EXPRESSION_LO) & (v <= C.EXPRESSION_HI)).all():
                return None
            out.expression[grp] = v
            pos += 6
        low_first[grp] = pos
        if info.low_cols.size:
            v = vals[base[:, None] + pos + np.arange(info.low_cols.size)]
            if ctx.divisor != 1:
                v = v / ctx.divisor
            with np.errstate(over="ignore"):
                v32 = v.astype(np.float32)
            if not np.isfinite(v32).all():
                return None
            if len(groups) == 1:
                out.values[:, info.low_cols] = v32
            else:
                out.values[grp[:, None], info.low_cols[None, :]] = v32
    err, warn = C.classify_range(out.values.astype(np.float64), out.mask, ctx.range_check)
    if err.any():
        return None
    if warn.any():
        vnl = np.flatnonzero(vb == 10)
        line_start = np.concatenate(([0], vnl[:-1] + 1))
        for c in np.flatnonzero(warn.any(axis=0)):
            rows = np.flatnonzero(warn[:, c])
            r = int(rows[0])
            info = infos[int(ids[r])]
            rank = int(np.searchsorted(info.low_cols, c))
            tok = int(vfirst[r] + 1 + low_first[r] + rank)
            col = int(starts[tok] - line_start[r]) + 1
            fap_id = int(c) + 1
            msg = C.range_text(fap_id, float(out.values[r, c]), ctx.range_check)
            assert ctx.ranges is not None          # set with the context (Context.start)
            ctx.ranges.add(fap_id, msg, int(vlno[r]), col, int(frames[r]), count=int(rows.size))
    ctx.prev_frame, ctx.prev_line = int(frames[-1]), int(vlno[-1])
    return out


def parse_block(ctx: Context, b: np.ndarray, lnos: np.ndarray, codec: str = "utf-8") -> Chunk:
    """Records from a block of content-line bytes (see :func:`fast_block`): the fast path, falling back to
    the reference path, which raises the first problem with its exact position (``codec`` decodes the block
    for it, so columns count characters)."""
    out = fast_block(ctx, b, lnos)
    if out is None:
        lines = bytes(b).decode(codec).split("\n")[:-1]
        out = slow_chunk(ctx, lines[0::2], lnos[0::2].tolist(), lines[1::2], lnos[1::2].tolist())
    return out
