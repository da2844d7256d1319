"""One error hierarchy for everything mpeg4fa raises on purpose.

``Mpeg4faError`` is the base.  Text inputs (``.wrl``, BT, ``.fap``, timing files) raise :class:`ParseError`
carrying ``source:line:col`` and a caret snippet; binary inputs carry a byte offset.  The CLI turns any
``Mpeg4faError`` into ``path:line:col: error: message`` on stderr and exit status 2; any other exception is a
bug.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field


def line_col(doc: str, pos: int) -> tuple[int, int]:
    """1-based (line, column) of character offset ``pos`` in ``doc`` (LF, CRLF or CR line ends)."""
    pos = max(0, min(pos, len(doc)))
    head = doc[:pos]
    line = head.count("\n") + head.count("\r") - head.count("\r\n") + 1
    last = max(head.rfind("\n"), head.rfind("\r"))
    return line, pos - last


_PATH_HEAD = re.compile(r"^([^\s:]+\.[A-Za-z0-9]{1,8}|[^\s:]*/[^\s:]*): (.*)$", re.S)


class Mpeg4faError(Exception):
    """Base class of the errors mpeg4fa raises on purpose.

    ``source`` (a path) and ``byte_offset`` may be given as keywords; the CLI prints ``source:@OFFSET: error:
    message`` (or ``source: error: message``).  Without them, a message written as ``"PATH: text"`` (PATH with
    a file suffix or a slash) is printed the same way (:meth:`split`).
    """

    source: str | None
    byte_offset: int | None

    def __init__(self, *args: object, source: str | None = None, byte_offset: int | None = None) -> None:
        super().__init__(*args)
        if source is not None:
            self.source = str(source)
        if byte_offset is not None:
            self.byte_offset = int(byte_offset)

    def location(self) -> str:
        """``file:line:col`` (or ``file:@byte``, ``file``, empty) for CLI messages."""
        src = getattr(self, "source", None)
        off = getattr(self, "byte_offset", None)
        if src:
            return f"{src}:@{off}" if off is not None else str(src)
        return ""

    def split(self) -> tuple[str, str]:
        """(location, message) for the CLI's one-line ``location: error: message`` form."""
        loc, msg = self.location(), self.message
        if not loc:
            m = _PATH_HEAD.match(msg)
            if m:
                return m.group(1), m.group(2)
        return loc, msg

    @property
    def message(self) -> str:
        return str(self.args[0]) if self.args else self.__class__.__name__


class ParseError(Mpeg4faError, ValueError):
    """Malformed text (or binary) input, with its position.

    Either give ``doc`` and ``pos`` (character offset; line and column are computed) or ``line``/``col``
    directly, or ``byte_offset`` for binary inputs.  ``str()`` is ``source:line:col: msg`` followed by the
    offending line and a caret.
    """

    def __init__(
        self,
        msg: str,
        doc: str | None = None,
        pos: int | None = None,
        source: str = "<string>",
        *,
        line: int | None = None,
        col: int | None = None,
        byte_offset: int | None = None,
        snippet: str | None = None,
    ) -> None:
        self.msg = msg
        self.source = source
        self.pos = pos
        self.byte_offset = byte_offset
        if doc is not None and pos is not None:
            line, col = line_col(doc, pos)
            if snippet is None:
                lines = doc.splitlines()
                snippet = lines[line - 1] if 0 < line <= len(lines) else ""
        self.lineno = line
        self.colno = col
        self.snippet = snippet
        super().__init__(msg)

    def location(self) -> str:
        if self.lineno is not None:
            return f"{self.source}:{self.lineno}:{self.colno or 1}"
        if self.byte_offset is not None:
            return f"{self.source}:@{self.byte_offset}"
        return self.source or ""

    def __str__(self) -> str:
        head = f"{self.location()}: {self.msg}"
        if self.snippet is not None and self.colno is not None and len(self.snippet) < 500 \
                and self.snippet.replace("\t", " ").isprintable():  # never echo binary bytes
            caret = " " * (max(self.colno, 1) - 1) + "^"
            return f"{head}\n    {self.snippet.expandtabs(1)}\n    {caret}"
        return head


class ValidationError(Mpeg4faError, ValueError):
    """Input that parses but breaks a rule (a FaceDefMesh count, a FAPU, a value range).

    ``source``/``line``/``col`` are optional; when known they are shown like a ParseError's.
    """

    def __init__(self, msg: str, source: str | None = None, line: int | None = None,
                 col: int | None = None) -> None:
        self.msg = msg
        self.source = source
        self.lineno = line
        self.colno = col
        super().__init__(msg)

    def location(self) -> str:
        if self.source and self.lineno is not None:
            return f"{self.source}:{self.lineno}:{self.colno or 1}"
        return self.source or ""

    def __str__(self) -> str:
        loc = self.location()
        return f"{loc}: {self.msg}" if loc else self.msg


class LimitError(ParseError):
    """An input exceeded a safety limit (nesting depth, file size, node count, expanded instances)."""


class UnsupportedError(Mpeg4faError):
    """A valid input that mpeg4fa deliberately does not handle (binary BIFS, BAP files, DCT planes...)."""


class MissingDependencyError(UnsupportedError, ImportError):
    """An optional dependency or system library (OpenGL, espeak-ng) is not available."""


class ExportError(Mpeg4faError):
    """An output file could not be written."""


@dataclass
class Diagnostic:
    """A positioned warning or note (not an exception): what readers collect in ``--lenient`` mode and
    what ``decode`` reports (D11).  ``severity`` is ``"error"``, ``"warning"`` or ``"info"``."""

    message: str
    source: str = ""
    line: int | None = None
    col: int | None = None
    severity: str = "warning"
    code: str = ""
    extra: dict = field(default_factory=dict)

    def location(self) -> str:
        if self.line is not None:
            return f"{self.source}:{self.line}:{self.col or 1}"
        return self.source

    def __str__(self) -> str:
        loc = self.location()
        return f"{loc}: {self.severity}: {self.message}" if loc else f"{self.severity}: {self.message}"


__all__ = [
    "Mpeg4faError", "ParseError", "ValidationError", "LimitError", "UnsupportedError",
    "MissingDependencyError", "ExportError", "Diagnostic", "line_col",
]
