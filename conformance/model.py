"""Plain data that describes a conformance case: a face scene and a FAP stream (no mpeg4fa imports).

The same objects feed the text emitters (:mod:`conformance.emit`, which write ``scene.wrl`` and ``stream.fap``)
and the independent reference decoder (:mod:`conformance.reference`, which computes ``expected.npz``).

Vectors are tuples of floats in model units; rotations are (axis x, y, z, angle in radians).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

Vec3 = tuple[float, float, float]
Rot = tuple[float, float, float, float]


@dataclass(eq=False)
class Mesh:
    """An IndexedFaceSet with its own Coordinate.  points: local coordinates; faces: polygons (no -1)."""

    name: str
    points: list[Vec3]
    faces: list[list[int]]
    #: extra IndexedFaceSet fields written verbatim (e.g. "solid FALSE"); no effect on geometry.
    extra: str = ""


@dataclass(eq=False)
class Shape:
    """A Shape whose geometry is ``mesh`` (DEF'd at its first appearance in the file, USE'd afterwards)."""

    mesh: Mesh
    material: bool = False


@dataclass(eq=False)
class Xf:
    """A VRML97 Transform.  ``name`` is its DEF name (needed when a FaceDefTransform drives it)."""

    name: str | None
    children: list["Child"] = field(default_factory=list)
    translation: Vec3 = (0.0, 0.0, 0.0)
    rotation: Rot = (0.0, 0.0, 1.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    scale_orientation: Rot = (0.0, 0.0, 1.0, 0.0)
    center: Vec3 = (0.0, 0.0, 0.0)


@dataclass(eq=False)
class Group:
    """A VRML97 Group (no transform of its own)."""

    children: list["Child"] = field(default_factory=list)


Child = Union[Xf, Shape, Group]


@dataclass(eq=False)
class MeshEntry:
    """A FaceDefMesh: ``displacements`` as written in the file (vertex-major unless the case says otherwise)."""

    mesh: Mesh
    borders: list[int]
    indices: list[int]
    displacements: list[Vec3]


@dataclass(eq=False)
class XfEntry:
    """A FaceDefTransform.  ``field_id`` None means the field is not written (default 1 = rotation, D4)."""

    xf: Xf
    field_id: int | None = None
    rotation_def: Rot | None = None
    scale_def: Vec3 | None = None
    translation_def: Vec3 | None = None


@dataclass(eq=False)
class Table:
    """A FaceDefTables node.  ``select`` None means highLevelSelect is not written (default 1)."""

    fap: int
    select: int | None = None
    meshes: list[MeshEntry] = field(default_factory=list)
    xforms: list[XfEntry] = field(default_factory=list)


@dataclass(eq=False)
class FapNode:
    """A scene FAP node (D17): low-level fields by FAP number, written with the given field names.

    low: FAP number -> value; names: FAP number -> field name to write (default: the GPAC/BIFS name).
    viseme: (select1, select2, blend, def) or None; expression: the six FAP 2 values or None.
    """

    low: dict[int, int] = field(default_factory=dict)
    names: dict[int, str] = field(default_factory=dict)
    viseme: tuple[int, int, int, int] | None = None
    expression: tuple[int, int, int, int, int, int] | None = None


@dataclass(eq=False)
class Face:
    """A Face node with its FDP.

    feature_points: featurePointsCoord points in fdp_index order (D12), or None for no featurePointsCoord.
    face_extra / fdp_extra: extra fields written verbatim inside Face / FDP (fit, ttsSource, renderedFace,
    textureCoord, useOrthoTexture); they have no effect on geometry (D8, D16).
    graph_first: write faceSceneGraph before faceDefTables (DEFs then live in the graph, tables USE them).
    """

    feature_points: list[Vec3] | None
    tables: list[Table]
    graph: list[Child]
    def_name: str | None = None
    fap_node: FapNode | None = None
    face_extra: str = ""
    fdp_extra: str = ""
    graph_first: bool = False


@dataclass(eq=False)
class Scene:
    """A whole scene file: Face nodes in document order, optionally wrapped in a Transform (ignored, D9).

    fmt: "vrml" (``#VRML V2.0 utf8`` header, scene.wrl) or "bt" (no header, scene.bt).
    bifs: write the BIFS-typed form of D18 (form (b) of rule 2 and rule 3) instead of the IndexedFaceSet form.
    """

    faces: list[Face]
    wrap: Xf | None = None
    fmt: str = "vrml"
    header_comment: str = ""
    #: the BIFS-typed form (D18): every Shape DEF'd, FaceDefMesh names the Shape of its IndexedFaceSet, and a
    #: BT scene's top level is one OrderedGroup
    bifs: bool = False


@dataclass(eq=False)
class Record:
    """One .fap record: frame number, low-level values (FAP number -> value in FAPU/AU counts), FAP 1 and FAP 2.

    vis: (viseme_select1, viseme_select2, viseme_blend, viseme_def) when FAP 1 is masked.
    expr: (e1, i1, e2, i2, init_face, expression_def) when FAP 2 is masked.
    """

    frame: int
    low: dict[int, float] = field(default_factory=dict)
    vis: tuple[int, int, int, int] | None = None
    expr: tuple[int, int, int, int, int, int] | None = None


@dataclass(eq=False)
class Dialect:
    """How the .fap text is written (D14 dialect features); none changes the decoded values."""

    version: str = "2.1"
    name: str = "conformance"
    header_count: int | None = None          # None: the number of records
    line_end: str = "\n"
    bom: bool = False
    latin1: bool = False                     # encode the file as Latin-1 (name should then hold non-ASCII)
    comments: bool = False                   # comment and blank lines before the header and between lines
    tabs: bool = False                       # tab separators
    mask69: bool = False                     # Greta's 69th mask token 0
    greta_fap1: bool = False                 # FAP 1 as one value when vis == (v, 0, 63, 0)
    decimal_frames: bool = False             # frame numbers written as "12.0"
    exponent_values: bool = False            # integral low-level values written as e.g. "1.2e2"


@dataclass(eq=False)
class Stream:
    """A .fap stream: fps and records (frame numbers strictly increasing)."""

    fps: float
    records: list[Record]
    dialect: Dialect = field(default_factory=Dialect)
