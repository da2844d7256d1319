"""The validator's stable finding codes: code -> (severity, one-line title).  ``mpeg4fa validate
--list-codes`` prints this table; the README lists it too."""

from __future__ import annotations

from dataclasses import dataclass

ERROR, WARNING, INFO = "error", "warning", "info"


@dataclass(frozen=True)
class Code:
    code: str
    severity: str
    title: str


_TABLE = [
    # syntax / types (the scene parser)
    ("SYN001", ERROR, "the scene does not parse (syntax, node or field type, value count, limits)"),
    ("SYN002", ERROR, "no Face node, or the Face has no FDP"),
    # BIFS node types (D18)
    ("BIF001", WARNING, "a node outside its field's BIFS node data type (D18 rule 1); an error with --strict-bifs"),
    ("BIF002", ERROR, "with --strict-bifs: a BT scene whose top level is not one Group or OrderedGroup (D18)"),
    # FDP feature points and FAPU (D1, D12)
    ("FDP001", WARNING, "featurePointsCoord has fewer than 84 points (missing ones are named)"),
    ("FDP002", ERROR, "featurePointsCoord has more than 84 points"),
    ("FDP003", ERROR, "a FAPU distance is zero or negative, or its feature points are missing (D1)"),
    ("FDP004", WARNING, "FAPU ratios are implausible for a human face (e.g. MW0/ES0)"),
    ("FDP005", WARNING, "a feature point is far from the surface of every mesh"),
    ("FDP006", WARNING, "a left/right feature-point pair is not roughly mirror-symmetric"),
    ("FDP007", INFO, "right-eye IRISD0 (3.2.y - 3.4.y) differs from the left-eye value used for decoding"),
    # FaceDefTables (D2, D4, D5, D13)
    ("TAB001", ERROR, "fapID outside 1..68"),
    ("TAB002", WARNING, "several FaceDefTables for the same FAP key; their effects add (D13)"),
    ("TAB003", WARNING, "a FAP 1/2 table whose highLevelSelect is never selected (D5)"),
    ("TAB004", ERROR, "intervalBorders not strictly increasing, fewer than 2, or without exactly one 0 (D2)"),
    ("TAB005", ERROR, "displacements count is not K x (N-1) (D2)"),
    ("TAB006", ERROR, "coordIndex of a FaceDefMesh is out of range or repeats a vertex (D2)"),
    ("TAB007", ERROR, "faceSceneGraphNode is missing, of the wrong type, or not in faceSceneGraph (D2, D4, D9)"),
    ("TAB008", ERROR, "FaceDefTransform fieldId is not 1, 2 or 3, or its rotation axis is zero (D4)"),
    ("TAB009", WARNING, "a FaceDefMesh lists no vertices (no effect)"),
    # coverage (D11)
    ("COV001", INFO, "a low-level FAP, viseme or expression has no table"),
    ("COV002", WARNING, "a FAP group, FAP 1 (visemes) or FAP 2 (expressions) is only partly covered"),
    # motion at the extremes
    ("MOT001", WARNING, "a FAP moves its feature point against its documented direction"),
    ("MOT002", WARNING, "a FAP moves its feature point by an amount that does not scale with its FAPU"),
    ("MOT003", WARNING, "mirrored FAPs do not move mirrored points mirror-wise"),
    ("MOT004", WARNING, "an eyelid passes through the eyeball, or does not close at its extreme"),
    ("MOT005", WARNING, "triangles flip or become degenerate at a FAP extreme"),
    ("MOT006", WARNING, "upper and lower lips cross at a lip FAP extreme"),
    ("MOT007", WARNING, "a FAP with a table moves nothing near its feature point"),
    # mesh sanity
    ("MSH001", WARNING, "degenerate faces (repeated index or zero area)"),
    ("MSH002", WARNING, "duplicate faces"),
    ("MSH003", WARNING, "non-manifold edges (shared by more than two faces)"),
    ("MSH004", INFO, "unreferenced vertices"),
    ("MSH005", ERROR, "IndexedFaceSet coordIndex out of range"),
    # streams
    ("STR001", ERROR, "the stream does not parse"),
    ("STR002", WARNING, "the stream uses a FAP, viseme or expression the model cannot animate (D11)"),
    ("STR003", WARNING, "a stream value is outside its documented range (D10)"),
    ("STR004", INFO, "a FAP group is only partly transmitted in a frame where others of its group are"),
]

CODES: dict[str, Code] = {c: Code(c, s, t) for c, s, t in _TABLE}


def severity_of(code: str) -> str:
    return CODES[code].severity
