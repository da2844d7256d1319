"""The parser's readers of plain (non-node) field values: SFBool, strings, SFImage and the numeric SF/MF
types (bracketed MF fields in bulk with numpy, ``lexer.bulk_numbers``).  A mixin of
:class:`~mpeg4fa.scene.parser.Parser`: it uses the parser's ``lx`` (Lexer), ``limits``, ``format`` and
``err``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import LimitError
from .lexer import short
from .nodespec import ARITY
from .values import SFImage

if TYPE_CHECKING:
    from ..errors import ParseError
    from ..limits import Limits
    from .lexer import Lexer


class ValueReader:
    """Plain-value reading for :class:`~mpeg4fa.scene.parser.Parser` (see the module docstring)."""

    lx: Lexer            # the parser's, set in Parser.__init__
    format: str
    limits: Limits

    def err(self, msg: str, pos: int, cls: type[ParseError] = ...) -> ParseError:   # Parser.err
        raise NotImplementedError

    def _plain_value(self, ftype: str, what: str) -> Any:
        lx = self.lx
        if ftype == "SFBool":
            w, p = lx.word(f"TRUE or FALSE ({what})")
            if w == "TRUE" or (w == "true" and self.format == "bt"):
                return True
            if w == "FALSE" or (w == "false" and self.format == "bt"):
                return False
            raise self.err(f"expected TRUE or FALSE ({what}), found {short(w)!r}", p)
        if ftype == "SFString":
            return lx.string(f"a string ({what})")[0]
        if ftype == "MFString":
            return self._mfstring(what)
        if ftype == "SFImage":
            return self._sfimage(what)
        n = ARITY[ftype]
        is_int = ftype in ("SFInt32", "MFInt32")
        if ftype.startswith("SF"):
            if n == 1:
                return lx.number(is_int, what)
            return np.array([lx.number(False, what) for _ in range(n)], dtype=np.float64)
        # MF numeric
        p = lx.skip()
        if p < lx.n and lx.text[p] == "[":
            flat = lx.bulk_numbers(is_int, what)
        else:
            flat = np.array([lx.number(is_int, what) for _ in range(n)],
                            dtype=np.int64 if is_int else np.float64)
        if flat.size > self.limits.max_values:
            raise self.err(f"{what}: {flat.size} values, more than max_values={self.limits.max_values}",
                           p, LimitError)
        if n == 1:
            return flat
        if flat.size % n:
            raise self.err(f"{what}: {flat.size} values is not a multiple of {n} (each item has {n} numbers)",
                           p)
        return flat.reshape(-1, n)

    def _mfstring(self, what: str) -> list[str]:
        lx = self.lx
        p = lx.skip()
        if p < lx.n and lx.text[p] == "[":
            lx.pos = p + 1
            out: list[Any] = []
            while True:
                q = lx.skip()
                if q < lx.n and lx.text[q] == "]":
                    lx.pos = q + 1
                    return out
                if q >= lx.n:
                    line, col = lx.line_col(p)
                    raise self.err(f"unexpected end of file: expected ']' to close {what} opened at {line}:{col}",
                                   q)
                out.append(lx.string(f"a string or ']' ({what})")[0])
        return [lx.string(f"a string or '[' ({what})")[0]]

    def _sfimage(self, what: str) -> SFImage:
        lx = self.lx
        p = lx.skip()
        w = int(lx.number(True, what + " width"))       # is_int=True: the lexer returns ints
        h = int(lx.number(True, what + " height"))
        c = int(lx.number(True, what + " components"))
        if w < 0 or h < 0 or not 0 <= c <= 4 or (w * h and not c):
            raise self.err(f"{what}: bad image header {w} {h} {c} (components must be 1..4)", p)
        count = w * h
        if count > self.limits.max_values or count > lx.n:
            raise self.err(f"{what}: image of {w}x{h} pixels is larger than the input", p, LimitError)
        pixels = np.array([lx.number(True, what + " pixel") for _ in range(count)], dtype=np.int64)
        return SFImage(w, h, c, pixels)
