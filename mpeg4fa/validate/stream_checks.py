"""Stream checks (STR*): what a FAP stream uses that the model cannot animate (D11), values outside their
documented ranges (D10) and FAP groups only partly transmitted."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import spec
from ..errors import ParseError
from .findings import Collector


def check_stream(model, stream, col: Collector, read_options: dict | None = None) -> None:
    from ..fap import FapStream
    from ..fba.streams import read_stream

    if not isinstance(stream, FapStream):
        try:
            stream = read_stream(Path(stream), **(read_options or {}))   # .fap or FBA (by its start code)
        except ParseError as exc:
            col.findings.append(_finding(exc, str(stream)))
            return
    src = stream.source

    def at(t: int):
        from ..scene.nodes import SourcePos

        line = int(stream.record_lines[t]) if stream.record_lines is not None and len(stream.record_lines) else 0
        return SourcePos(src, line, 1) if line else SourcePos(src, 1, 1)

    # STR003: value ranges (the reader's own diagnostics carry positions)
    for d in stream.warnings:
        if "range" in d.message:
            from ..scene.nodes import SourcePos

            col.add("STR003", d.message, SourcePos(d.source or src, d.line or 1, d.col or 1))
    if model is not None:
        for f in range(3, 69):
            used = stream.mask[:, f - 1] & (stream.values[:, f - 1] != 0)
            if used.any() and not model.has_table(f):
                t = int(np.argmax(used))
                col.add("STR002", f"FAP {f} ({spec.fap(f).name}) is used (first in frame "
                        f"{stream.frame_numbers[t]}) but {model.name} has no table for it (D11)", at(t))
        # FAP 1 (D5): v1 weighs b, v2 weighs 63 - b; FAP 2: e1 weighs i1, e2 weighs i2
        vis, ex = stream.viseme, stream.expression
        high = (
            (1, 14, stream.mask[:, 0], ((vis[:, 0], vis[:, 2] > 0), (vis[:, 1], vis[:, 2] < 63)),
             lambda k: f"viseme {k} ({spec.viseme(k).label})"),
            (2, 6, stream.mask[:, 1], ((ex[:, 0], ex[:, 1] > 0), (ex[:, 2], ex[:, 3] > 0)),
             lambda k: f"expression {k} ({spec.expression(k).name})"),
        )
        for fap_id, top, masked, slots, label in high:
            for k in range(1, top + 1):
                used = masked & np.logical_or.reduce([(sel == k) & amp for sel, amp in slots])
                if used.any() and not model.has_table(fap_id, k):
                    t = int(np.argmax(used))
                    col.add("STR002", f"{label(k)} is used (first in frame {stream.frame_numbers[t]}) but "
                            f"{model.name} has no table for it (D11)", at(t))
    # STR004: groups partly transmitted
    for g in spec.fap_groups():
        if g.number == 1:
            continue
        cols = [f - 1 for f in g.fap_ids]
        m = stream.mask[:, cols]
        partial = m.any(axis=1) & ~m.all(axis=1)
        if partial.any():
            t = int(np.argmax(partial))
            col.add("STR004", f"FAP group {g.number} ({g.name}) is partly transmitted in {int(partial.sum())} "
                    f"frames (first: frame {stream.frame_numbers[t]})", at(t))


def _finding(exc: ParseError, source: str):
    from .codes import CODES
    from .findings import Finding

    return Finding("STR001", CODES["STR001"].severity, exc.msg, exc.source or source, exc.lineno, exc.colno)
