"""Finding objects and the collector the checks write into."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from .codes import CODES


@dataclass(frozen=True)
class Finding:
    """One validator finding: stable ``code``, ``severity`` (error/warning/info), where, message, hint."""

    code: str
    severity: str
    message: str
    source: str = ""
    line: int | None = None
    col: int | None = None
    hint: str = ""

    def location(self) -> str:
        if self.line is not None:
            return f"{self.source}:{self.line}:{self.col or 1}"
        return self.source

    def as_dict(self) -> dict:
        return asdict(self)

    def __str__(self) -> str:
        text = f"{self.location()}: {self.severity}: {self.code} {self.message}"
        return text + (f" (hint: {self.hint})" if self.hint else "")


class Collector:
    """Collects findings, positioned at a node or field (``SourcePos``), filtered by select/ignore."""

    def __init__(self, source: str, select: set[str] | None = None, ignore: set[str] | None = None) -> None:
        self.source = source
        self.select = select
        self.ignore = ignore or set()
        self.findings: list[Finding] = []

    def wants(self, code: str) -> bool:
        if any(code.startswith(p) for p in self.ignore):
            return False
        return self.select is None or any(code.startswith(p) for p in self.select)

    def add(self, code: str, message: str, pos=None, hint: str = "", severity: str | None = None) -> None:
        if not self.wants(code):
            return
        line = col = None
        source = self.source
        if pos is not None:
            line, col = pos.line, pos.col
            source = pos.source or source
        self.findings.append(Finding(code, severity or CODES[code].severity, message, source, line, col, hint))
