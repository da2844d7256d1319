"""Low-level reading of VRML97 / BT text: whitespace and comments, words, strings, numbers, and the bulk
(numpy) conversion of bracketed numeric MF fields.

All functions work on ``(text, pos)`` and either return the new position (and a value) or raise
:class:`~mpeg4fa.errors.ParseError` at the exact offending character.  Commas are whitespace (VRML97 §5.1).
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np

from ..errors import LimitError, ParseError
from ..limits import MAX_NUMBER_CHARS
from .nodes import SourcePos

#: whitespace, commas and ``#`` comments (to end of line)
WS = re.compile(r"(?:[\s,]++|#[^\n]*+)*+")
#: a word: identifier, keyword, number or ``node.field``; VRML97 Id characters plus . + - for numbers
WORD = re.compile(r"[^\x00-\x20\"#',\[\\\]{}\x7f]+")
#: a double-quoted string with backslash escapes of " and \
STRING = re.compile(r'"((?:[^"\\]++|\\.)*+)"', re.S)
#: a VRML97 identifier (first character not a digit, + - or .)
IDENT = re.compile(r"[^\x00-\x20\"#',.\[\\\]{}\x7f0-9+\-][^\x00-\x20\"#',.\[\\\]{}\x7f]*+")
#: numbers: possessive quantifiers, so a long digit run that then fails costs linear time (issue #29)
FLOAT = re.compile(r"[+-]?(?:\d++(?:\.\d*+)?|\.\d++)(?:[eE][+-]?\d++)?")
INT = re.compile(r"[+-]?(?:0[xX][0-9a-fA-F]++|\d++)")
NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.I)
_UNESCAPE = re.compile(r"\\(.)", re.S)

INT32_MIN, INT32_MAX = -(2 ** 31), 2 ** 31 - 1


def describe(text: str, pos: int) -> str:
    """A short human description of what stands at ``pos`` (for 'found ...' in messages)."""
    if pos >= len(text):
        return "end of file"
    m = WORD.match(text, pos)
    if m:
        w = m.group()
        return repr(w if len(w) <= 40 else w[:37] + "...")
    ch = text[pos]
    if ch == '"':
        return "a string"
    return repr(ch)


def short(tok: str, n: int = 40) -> str:
    """A token shortened for messages."""
    return tok if len(tok) <= n else tok[:n - 3] + "..."


def unescape(raw: str) -> str:
    return _UNESCAPE.sub(r"\1", raw) if "\\" in raw else raw


def escape(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


class SourceText:
    """The (LF-normalised) text a scene was read from, kept by nodes for :meth:`Node.item_where`."""

    __slots__ = ("text", "source", "_starts")

    def __init__(self, text: str, source: str) -> None:
        self.text = text
        self.source = source
        self._starts: list[int] | None = None

    def offset(self, line: int, col: int) -> int:
        if self._starts is None:
            self._starts = [0] + [m.end() for m in re.finditer("\n", self.text)]
        return self._starts[line - 1] + col - 1 if 0 < line <= len(self._starts) else -1

    def position(self, off: int) -> SourcePos:
        from bisect import bisect_right

        self.offset(1, 1)
        starts = self._starts or [0]
        i = bisect_right(starts, off) - 1
        return SourcePos(self.source, i + 1, off - starts[i] + 1)

    def item_pos(self, pos: SourcePos, arity: int, index: int) -> SourcePos | None:
        """Position of the first token of item ``index`` of the bracketed value starting at ``pos``."""
        text = self.text
        off = self.offset(pos.line, pos.col)
        if off < 0 or off >= len(text):
            return None
        if text[off] != "[":
            return self.position(off) if index == 0 else None
        want, k, p = index * arity, 0, off + 1
        while True:
            p = WS.match(text, p).end()  # type: ignore[union-attr]  # WS matches the empty string
            if p >= len(text) or text[p] in "]{}[":
                return None
            if k == want:
                return self.position(p)
            m = STRING.match(text, p) if text[p] == '"' else WORD.match(text, p)
            if not m:
                return None
            p = m.end()
            k += 1


class Lexer:
    """Cursor over a source text.  ``pos`` is a character offset into ``text`` (line ends normalised to LF)."""

    __slots__ = ("text", "source", "pos", "n", "_lc_pos", "_lc_line", "src")

    def __init__(self, text: str, source: str) -> None:
        if "\r" in text:
            text = text.replace("\r\n", "\n").replace("\r", "\n")
        self.text = text
        self.source = source
        self.pos = 0
        self.n = len(text)
        self._lc_pos = 0
        self._lc_line = 1
        self.src = SourceText(text, source)

    # -- positions and errors -------------------------------------------------------------------------------
    def line_col(self, pos: int) -> tuple[int, int]:
        """1-based (line, col) of ``pos``; incremental, O(distance) for increasing positions."""
        text = self.text
        if pos < self._lc_pos:
            self._lc_line -= text.count("\n", pos, self._lc_pos)
        else:
            self._lc_line += text.count("\n", self._lc_pos, pos)
        self._lc_pos = pos
        return self._lc_line, pos - text.rfind("\n", 0, pos)

    def error(self, msg: str, pos: int | None = None, cls: type[ParseError] = ParseError) -> ParseError:
        pos = self.pos if pos is None else pos
        line, col = self.line_col(min(pos, self.n))
        lines_start = self.text.rfind("\n", 0, pos) + 1
        end = self.text.find("\n", pos)
        snippet = self.text[lines_start:end if end >= 0 else self.n]
        return cls(msg, source=self.source, line=line, col=col, snippet=snippet)

    # -- tokens -----------------------------------------------------------------------------------------------
    def skip(self) -> int:
        """Skip whitespace/commas/comments; return the new position."""
        self.pos = WS.match(self.text, self.pos).end()  # type: ignore[union-attr]  # WS matches ''
        return self.pos

    def peek(self) -> str:
        """The next significant character ('' at end of file), after skipping whitespace."""
        p = self.skip()
        return self.text[p] if p < self.n else ""

    def word(self, what: str) -> tuple[str, int]:
        """Read a word; error "expected <what>" if none.  Returns (word, start)."""
        p = self.skip()
        m = WORD.match(self.text, p)
        if not m:
            raise self.error(f"expected {what}, found {describe(self.text, p)}", p)
        self.pos = m.end()
        return m.group(), p

    def ident(self, what: str) -> tuple[str, int]:
        w, p = self.word(what)
        if not IDENT.fullmatch(w):
            raise self.error(f"expected {what}, found {w!r} (not a valid name)", p)
        return w, p

    def def_name(self, what: str) -> tuple[str, int]:
        """A DEF/USE name: a VRML97 identifier, also accepted (as exporters write them) when it starts with a
        digit or sign; never with '.', which ROUTE uses as separator."""
        w, p = self.word(what)
        if "." in w:
            raise self.error(f"expected {what}, found {short(w)!r} ('.' is not allowed in a DEF name)", p)
        return w, p

    def expect(self, ch: str, what: str) -> int:
        p = self.skip()
        if p >= self.n or self.text[p] != ch:
            raise self.error(f"expected {what}, found {describe(self.text, p)}", p)
        self.pos = p + 1
        return p

    def string(self, what: str) -> tuple[str, int]:
        p = self.skip()
        if p >= self.n or self.text[p] != '"':
            raise self.error(f"expected {what}, found {describe(self.text, p)}", p)
        m = STRING.match(self.text, p)
        if not m:
            raise self.error("unterminated string (missing closing '\"')", p)
        self.pos = m.end()
        return unescape(m.group(1)), p

    # -- numbers ----------------------------------------------------------------------------------------------
    def long_token(self, tok: str, p: int, what: str) -> ParseError:
        """The :class:`LimitError` for a token too long to be a number (:data:`~mpeg4fa.limits.MAX_NUMBER_CHARS`)."""
        return self.error(f"token {short(tok)!r} has {len(tok)} characters where a number is expected "
                          f"({what}); numbers are limited to {MAX_NUMBER_CHARS} characters", p, LimitError)

    def float_token(self, tok: str, p: int, what: str, alt: str = "") -> float:
        if len(tok) > MAX_NUMBER_CHARS:
            raise self.long_token(tok, p, what)
        if FLOAT.fullmatch(tok):
            v = float(tok)
            if not math.isfinite(v):
                raise self.error(f"number {short(tok)!r} overflows float64 ({what})", p)
            return v
        if NONFINITE.fullmatch(tok):
            raise self.error(f"value {short(tok)!r} is not a finite number ({what})", p)
        if IDENT.fullmatch(tok):
            raise self.error(f"expected a number{alt} ({what}), found {short(tok)!r}", p)
        raise self.error(f"bad number {short(tok)!r}: expected a float ({what})", p)

    def int_token(self, tok: str, p: int, what: str, alt: str = "") -> int:
        if INT.fullmatch(tok):                         # linear (possessive); long ones fail the range below
            # more than 12 characters cannot be a 32-bit integer (and int() refuses > 4300 digits)
            body = tok.lstrip("+-")
            hexa = body[1:2] in ("x", "X")
            digits = (body[2:] if hexa else body).lstrip("0") or "0"    # int() only on <= 12 digits
            v = None if len(digits) > 12 else int(digits, 16 if hexa else 10) * (-1 if tok[0] == "-" else 1)
            if v is None or not INT32_MIN <= v <= INT32_MAX:
                raise self.error(f"integer {short(tok)} is outside the 32-bit range ({what})", p)
            return v
        if len(tok) > MAX_NUMBER_CHARS:
            raise self.long_token(tok, p, what)
        if IDENT.fullmatch(tok) and not NONFINITE.fullmatch(tok):
            raise self.error(f"expected an integer{alt} ({what}), found {short(tok)!r}", p)
        raise self.error(f"bad number {short(tok)!r}: expected an integer ({what})", p)

    def number(self, is_int: bool, what: str) -> int | float:
        p = self.skip()
        m = WORD.match(self.text, p)
        if not m:
            raise self.error(f"expected {'an integer' if is_int else 'a number'} ({what}), found "
                             f"{describe(self.text, p)}", p)
        self.pos = m.end()
        tok = m.group()
        return self.int_token(tok, p, what) if is_int else self.float_token(tok, p, what)

    def bulk_numbers(self, is_int: bool, what: str) -> np.ndarray:
        """Read ``[ n n n ... ]`` (the cursor is at ``[``) into a flat int64/float64 array.

        Fast path: find the closing ``]`` and convert the whole slice with numpy; the token-by-token slow path
        runs only when the slice holds a comment or the fast conversion fails, and raises at the exact bad
        token.
        """
        text = self.text
        start = self.pos  # at '['
        end = text.find("]", start + 1)
        if end >= 0:
            body = text[start + 1:end]
            if "#" not in body:
                arr = _fast_convert(body, is_int)
                if arr is not None:
                    self.pos = end + 1
                    return arr
        return self._slow_numbers(is_int, what, start)

    def _slow_numbers(self, is_int: bool, what: str, start: int) -> np.ndarray:
        text = self.text
        self.pos = start + 1
        out: list = []
        conv = self.int_token if is_int else self.float_token
        while True:
            p = self.skip()
            if p >= self.n:
                line, col = self.line_col(start)
                raise self.error(f"unexpected end of file: expected ']' to close {what} opened at {line}:{col}",
                                 p)
            if text[p] == "]":
                self.pos = p + 1
                break
            m = WORD.match(text, p)
            if not m:
                raise self.error(f"expected a number or ']' ({what}), found {describe(text, p)}", p)
            out.append(conv(m.group(), p, what, " or ']'"))
            self.pos = m.end()
        return np.array(out, dtype=np.int64 if is_int else np.float64)


def _fast_convert(body: str, is_int: bool) -> np.ndarray | None:
    """numpy conversion of a whitespace/comma separated number list, or None when the slow path must decide."""
    if "," in body:
        body = body.replace(",", " ")
    if not body.strip():
        return np.zeros(0, dtype=np.int64 if is_int else np.float64)
    if len(body) > MAX_NUMBER_CHARS and _longest_token(body) > MAX_NUMBER_CHARS:
        return None                      # the slow path refuses the over-long token at its position
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            arr = np.fromstring(body, dtype=np.int64 if is_int else np.float64, sep=" ")
    except (ValueError, DeprecationWarning):
        return None
    # numpy's int reader reads a lone sign (even "- 1") as a number: a sign must touch a digit (or '.' for
    # floats) — found by tests/test_scene_fuzz.py::test_bulk_fast_path_agrees_with_slow_path
    if ("-" in body or "+" in body) and (_LONE_SIGN_INT if is_int else _LONE_SIGN_FLOAT).search(body):
        return None
    if is_int:
        if arr.size and (arr.min() < INT32_MIN or arr.max() > INT32_MAX):
            return None
    elif not np.isfinite(arr).all():
        return None
    return arr


def _longest_token(body: str) -> int:
    """An upper bound of the longest token's length in ``body`` (commas already spaces): the longest run of
    UTF-8 bytes above 32 (a non-ASCII character counts its bytes; a control character, which the number reader
    refuses anyway, separates), found with numpy in one pass instead of splitting into strings."""
    b = np.frombuffer(body.encode("utf-8", "surrogatepass"), np.uint8)
    cuts = np.flatnonzero(b <= 32)
    if not cuts.size:
        return int(b.size)
    return int(max(cuts[0], b.size - 1 - cuts[-1], int(np.diff(cuts).max()) - 1 if cuts.size > 1 else 0))


#: a token longer than MAX_NUMBER_CHARS (the look-behind anchors it at a token start: linear time)
_LONG_TOKEN = re.compile(r"(?<![^\s,])[^\s,]{%d}" % (MAX_NUMBER_CHARS + 1))
_LONE_SIGN_INT = re.compile(r"[+-](?!\d)")
_LONE_SIGN_FLOAT = re.compile(r"[+-](?![\d.])")
