"""Helpers for writing cases: the D1 model's feature points, tiny meshes, streams, and the case records."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .model import Dialect, Face, Mesh, Record, Scene, Shape, Stream, Table

#: D1 worked example (Xface alice.fdp raw FAPU: ENS0 51, ES0 69, IRISD0 16, MNS0 30, MW0 50).
D1_POINTS = {
    "3.1": (34.5, 108.0, 20.0), "3.3": (34.5, 92.0, 20.0), "3.5": (34.5, 100.0, 18.0),
    "3.6": (-34.5, 100.0, 18.0), "9.15": (0.0, 49.0, 30.0), "2.2": (0.0, 19.0, 28.0),
    "8.3": (25.0, 18.0, 25.0), "8.4": (-25.0, 18.0, 25.0),
}
FP_INDEX = {"2.2": 1, "3.1": 14, "3.3": 16, "3.5": 18, "3.6": 19, "8.3": 45, "8.4": 46, "9.15": 67}
MNS = 30 / 1024
ES = 69 / 1024
ENS = 51 / 1024
IRISD = 16 / 1024
MW = 50 / 1024


def fp(n: int = 84, **over: tuple[float, float, float]) -> list[tuple[float, float, float]]:
    """``n`` feature points in D12 order: the D1 points, the others at (0, 0, 0) (labels as keys with '_'
    for '.', e.g. ``fp(p3_5=(-34.5, 100, 18))``)."""
    pts: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)] * n
    pts = list(pts)
    for label, i in FP_INDEX.items():
        if i < n:
            pts[i] = D1_POINTS[label]
    for key, p in over.items():
        label = key[1:].replace("_", ".")
        pts[FP_INDEX[label]] = p
    return pts


def strip(name: str, n: int = 4, y: float = 0.0) -> Mesh:
    """A strip of quads: 2n points (i, y, 0) and (i, y+1, 0); n-1 quads."""
    pts = [(float(i), y, 0.0) for i in range(n)] + [(float(i), y + 1.0, 0.0) for i in range(n)]
    faces = [[i, i + 1, n + i + 1, n + i] for i in range(n - 1)]
    return Mesh(name, pts, faces)


def tri(name: str, pts: list | None = None) -> Mesh:
    """A single triangle (D9 worked example geometry by default)."""
    return Mesh(name, pts or [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])


def stream(fps: float, records: list, **dialect: Any) -> Stream:
    """records: (frame, {fap: value}) or (frame, {fap: value}, vis, expr) tuples, or Record objects."""
    recs = []
    for r in records:
        if isinstance(r, Record):
            recs.append(r)
            continue
        frame, low, *rest = r
        vis = rest[0] if len(rest) > 0 else None
        expr = rest[1] if len(rest) > 1 else None
        recs.append(Record(frame, dict(low), vis, expr))
    return Stream(float(fps), recs, Dialect(**dialect))


def one_face(tables: list[Table], graph: list, points: Any = "d1", **kw: Any) -> Scene:
    """A scene with one Face; ``points`` defaults to the 84 D1 feature points (None: no featurePointsCoord)."""
    return Scene([Face(fp() if points == "d1" else points, tables, graph, **kw)])


def shapes(*meshes: Mesh) -> list:
    return [Shape(m) for m in meshes]


@dataclass(eq=False)
class Case:
    """A positive case: the scene and stream decode to the reference output within ``tol`` (model units).

    clause: the main DECISIONS clause (or feature); covers: every clause/feature tag the case exercises.
    hand: hand-computed checks from DECISIONS worked examples, (instance, frame index, vertex, (x, y, z)),
    asserted against the reference when the case is generated.
    """

    name: str
    clause: str
    title: str
    scene: Scene
    stream: Stream | None
    options: dict[str, Any] = field(default_factory=dict)
    covers: list[str] = field(default_factory=list)
    hand: list[tuple[int, int, int, tuple[float, float, float]]] = field(default_factory=list)
    tol: float = 1e-4
    #: edits the written .fap bytes (recoverable dialect problems the logical stream cannot express, D14.10)
    stream_edit: Any = None
    #: write the scene gzip-compressed as scene.wrl.gz (D9)
    gzip_scene: bool = False
    #: the stream as FBA bitstream bytes (written as stream.fba; ``stream`` then holds the values it decodes to)
    fba: Any = None


@dataclass(eq=False)
class ErrCase:
    """A negative case: decoding must fail with ``error`` (class name) at ``file``:line:col.

    scene / stream: model objects or raw text/bytes.  at: (needle, nth, offset) located in the file named by
    ``file`` to give line and column; None when the case checks no position.  contains: a substring of the
    message (lower-cased comparison).
    """

    name: str
    clause: str
    title: str
    scene: Any
    stream: Any
    error: str
    file: str
    at: tuple[str, int, int] | None
    options: dict[str, Any] = field(default_factory=dict)
    covers: list[str] = field(default_factory=list)
    contains: str = ""
    line_col: tuple[int, int] | None = None   # explicit position instead of ``at``
    byte_offset: int | None = None            # binary inputs (FBA bitstreams): the byte of the error
