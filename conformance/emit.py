"""Small text emitters for the conformance cases: VRML97 / BT scenes and ASCII .fap streams (D9, D14).

They write exactly what the case data says (also data that breaks a rule, for negative cases), so that the
files and the reference decoder see the same numbers.  A node is DEF'd where it first appears in the file and
USE'd afterwards (D9).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from .model import Child, Face, FapNode, Group, Mesh, Scene, Shape, Stream, Xf

_FAPS_CSV = Path(__file__).resolve().parents[1] / "mpeg4fa" / "spec" / "data" / "faps.csv"


def bifs_names() -> dict[int, str]:
    """FAP number -> BIFS FAP-node field name (faps.csv column bifs_name; D17)."""
    path = _FAPS_CSV
    if not path.is_file():  # installed wheel: the spec data sits in the mpeg4fa package
        import importlib.resources as ir
        path = Path(str(ir.files("mpeg4fa") / "spec" / "data" / "faps.csv"))
    with open(path, newline="", encoding="utf-8") as fh:
        return {int(r["fap_id"]): r["bifs_name"] for r in csv.DictReader(fh)}


def num(x: float) -> str:
    """A number as VRML/.fap text: integers without a fraction, others as the shortest exact decimal."""
    if isinstance(x, bool):
        raise TypeError("bool")
    if isinstance(x, int):
        return str(x)
    if not math.isfinite(x):
        return repr(x)
    if float(x).is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def vec(v) -> str:
    return " ".join(num(c) for c in v)


class _SceneWriter:
    def __init__(self, bifs: bool = False) -> None:
        self.defined: set[int] = set()
        self.lines: list[str] = []
        #: D18 form: Shapes get DEF names; FaceDefMesh names the Shape (the first one of its mesh)
        self.bifs = bifs
        self.shape_names: dict[int, str] = {}
        self.shape_of: dict[int, Shape] = {}
        self.shape_counts: dict[str, int] = {}

    def w(self, depth: int, text: str) -> None:
        self.lines.append("  " * depth + text)

    # --- geometry
    def ifs(self, m: Mesh, depth: int, prefix: str) -> None:
        if id(m) in self.defined:
            self.w(depth, f"{prefix}USE {m.name}")
            return
        self.defined.add(id(m))
        self.w(depth, f"{prefix}DEF {m.name} IndexedFaceSet {{")
        self.w(depth + 1, "coord Coordinate { point [ " + ", ".join(vec(p) for p in m.points) + " ] }")
        idx = " ".join(" ".join(str(i) for i in f) + " -1" for f in m.faces)
        self.w(depth + 1, f"coordIndex [ {idx} ]")
        if m.extra:
            self.w(depth + 1, m.extra)
        self.w(depth, "}")

    def child(self, c: Child, depth: int, prefix: str = "") -> None:
        if isinstance(c, Shape):
            if self.bifs:
                name = self.shape_names[id(c)]
                if id(c) in self.defined:
                    self.w(depth, f"{prefix}USE {name}")
                    return
                self.defined.add(id(c))
                self.w(depth, f"{prefix}DEF {name} Shape {{")
            else:
                self.w(depth, prefix + "Shape {")
            if c.material:
                self.w(depth + 1, "appearance Appearance { material Material { diffuseColor 0.8 0.6 0.5 } }")
            self.ifs(c.mesh, depth + 1, "geometry ")
            self.w(depth, "}")
        elif isinstance(c, Group):
            self.w(depth, prefix + "Group { children [")
            for cc in c.children:
                self.child(cc, depth + 1)
            self.w(depth, "] }")
        elif isinstance(c, Xf):
            self.xf(c, depth, prefix)
        else:  # pragma: no cover
            raise TypeError(type(c))

    def xf(self, x: Xf, depth: int, prefix: str = "") -> None:
        if x.name is not None and id(x) in self.defined:
            self.w(depth, f"{prefix}USE {x.name}")
            return
        self.defined.add(id(x))
        head = f"DEF {x.name} Transform {{" if x.name else "Transform {"
        self.w(depth, prefix + head)
        for fname, val, default in (("translation", x.translation, (0, 0, 0)), ("rotation", x.rotation, (0, 0, 1, 0)),
                                    ("scale", x.scale, (1, 1, 1)),
                                    ("scaleOrientation", x.scale_orientation, (0, 0, 1, 0)),
                                    ("center", x.center, (0, 0, 0))):
            if tuple(float(v) for v in val) != tuple(float(v) for v in default):
                self.w(depth + 1, f"{fname} {vec(val)}")
        self.w(depth + 1, "children [")
        for c in x.children:
            self.child(c, depth + 2)
        self.w(depth + 1, "]")
        self.w(depth, "}")

    # --- face nodes
    def tables(self, f: Face, depth: int) -> None:
        self.w(depth, "faceDefTables [")
        for t in f.tables:
            head = "FaceDefTables {" if (t.fap == 1 and t.select is None) else f"FaceDefTables {{ fapID {t.fap}"
            if t.select is not None:
                head += f" highLevelSelect {t.select}"
            self.w(depth + 1, head)
            if t.meshes:
                self.w(depth + 2, "faceDefMesh [")
                for e in t.meshes:
                    self.w(depth + 3, "FaceDefMesh {")
                    shape = self.shape_of.get(id(e.mesh)) if self.bifs else None
                    if shape is not None:
                        self.child(shape, depth + 4, "faceSceneGraphNode ")
                    else:
                        self.ifs(e.mesh, depth + 4, "faceSceneGraphNode ")
                    self.w(depth + 4, "intervalBorders [ " + " ".join(str(b) for b in e.borders) + " ]")
                    self.w(depth + 4, "coordIndex [ " + " ".join(str(i) for i in e.indices) + " ]")
                    self.w(depth + 4, "displacements [ " + ", ".join(vec(d) for d in e.displacements) + " ]")
                    self.w(depth + 3, "}")
                self.w(depth + 2, "]")
            if t.xforms:
                self.w(depth + 2, "faceDefTransform [")
                for e in t.xforms:
                    self.w(depth + 3, "FaceDefTransform {")
                    self.xf(e.xf, depth + 4, "faceSceneGraphNode ")
                    if e.field_id is not None:
                        self.w(depth + 4, f"fieldId {e.field_id}")
                    if e.rotation_def is not None:
                        self.w(depth + 4, f"rotationDef {vec(e.rotation_def)}")
                    if e.scale_def is not None:
                        self.w(depth + 4, f"scaleDef {vec(e.scale_def)}")
                    if e.translation_def is not None:
                        self.w(depth + 4, f"translationDef {vec(e.translation_def)}")
                    self.w(depth + 3, "}")
                self.w(depth + 2, "]")
            self.w(depth + 1, "}")
        self.w(depth, "]")

    def graph(self, f: Face, depth: int) -> None:
        self.w(depth, "faceSceneGraph [")
        for c in f.graph:
            self.child(c, depth + 1)
        self.w(depth, "]")

    def fap_node(self, n: FapNode, depth: int) -> None:
        names = bifs_names()
        self.w(depth, "fap FAP {")
        if n.viseme is not None:
            v = n.viseme
            self.w(depth + 1, f"viseme Viseme {{ viseme_select1 {v[0]} viseme_select2 {v[1]} viseme_blend {v[2]} "
                              f"viseme_def {'TRUE' if v[3] else 'FALSE'} }}")
        if n.expression is not None:
            e = n.expression
            self.w(depth + 1, f"expression Expression {{ expression_select1 {e[0]} expression_intensity1 {e[1]} "
                              f"expression_select2 {e[2]} expression_intensity2 {e[3]} "
                              f"init_face {'TRUE' if e[4] else 'FALSE'} "
                              f"expression_def {'TRUE' if e[5] else 'FALSE'} }}")
        for fap in sorted(n.low):
            self.w(depth + 1, f"{n.names.get(fap, names[fap])} {num(n.low[fap])}")
        self.w(depth, "}")

    def name_shapes(self, f: Face) -> None:
        """D18 form: a DEF name for every Shape of the graph (mesh name + "Shape", numbered when a mesh has
        several Shapes) and the first Shape (document order) of each mesh."""
        stack: list = list(reversed(f.graph))
        used = self.shape_counts
        while stack:
            c = stack.pop()
            if isinstance(c, Shape):
                if id(c) in self.shape_names:
                    continue
                base = c.mesh.name + "Shape"
                k = used.get(base, 0)
                used[base] = k + 1
                self.shape_names[id(c)] = base if k == 0 else f"{base}{k + 1}"
                self.shape_of.setdefault(id(c.mesh), c)
            elif isinstance(c, (Group, Xf)):
                stack.extend(reversed(c.children))

    def face(self, f: Face, depth: int) -> None:
        if self.bifs:
            self.name_shapes(f)
        self.w(depth, f"DEF {f.def_name} Face {{" if f.def_name else "Face {")
        self.w(depth + 1, "fdp FDP {")
        if f.feature_points is not None:
            self.w(depth + 2, "featurePointsCoord Coordinate { point [")
            for p in f.feature_points:
                self.w(depth + 3, vec(p) + ",")
            self.w(depth + 2, "] }")
        if f.graph_first:
            self.graph(f, depth + 2)
            self.tables(f, depth + 2)
        else:
            self.tables(f, depth + 2)
            self.graph(f, depth + 2)
        if f.fdp_extra:
            self.w(depth + 2, f.fdp_extra)
        self.w(depth + 1, "}")
        if f.fap_node is not None:
            self.fap_node(f.fap_node, depth + 1)
        if f.face_extra:
            self.w(depth + 1, f.face_extra)
        self.w(depth, "}")


def scene_text(scene: Scene) -> str:
    """The scene as VRML97 (``#VRML V2.0 utf8``) or BT text, LF line ends."""
    sw = _SceneWriter(scene.bifs)
    if scene.fmt == "vrml":
        sw.lines.append("#VRML V2.0 utf8")
    if scene.header_comment:
        sw.lines.append("# " + scene.header_comment)
    top = scene.bifs and scene.fmt == "bt"  # D18 rule 3: one OrderedGroup at the top of BT
    if top:
        sw.lines.append("OrderedGroup { children [")
    depth = 0
    if scene.wrap is not None:
        x = scene.wrap
        sw.w(0, "Transform {")
        sw.w(1, f"translation {vec(x.translation)} rotation {vec(x.rotation)} scale {vec(x.scale)}")
        sw.w(1, "children [")
        depth = 2
    for f in scene.faces:
        sw.face(f, depth)
    if scene.wrap is not None:
        sw.w(1, "]")
        sw.w(0, "}")
    if top:
        sw.lines.append("] }")
    return "\n".join(sw.lines) + "\n"


def fap_bytes(stream: Stream) -> bytes:
    """The stream as an ASCII .fap file with the dialect features of ``stream.dialect`` (D14)."""
    d = stream.dialect
    sep = "\t" if d.tabs else " "
    lines: list[str] = []
    if d.comments:
        lines += ["# conformance stream", "", "   # indented comment"]
    count = len(stream.records) if d.header_count is None else d.header_count
    lines.append(sep.join([d.version, d.name, num(stream.fps), str(count)]))
    for rec in stream.records:
        if d.comments:
            lines += ["", "# record " + str(rec.frame)]
        mask = ["0"] * 68
        greta = d.greta_fap1 and rec.vis is not None and rec.vis[1:] == (0, 63, 0)
        if rec.vis is not None:
            mask[0] = "1"
        if rec.expr is not None:
            mask[1] = "1"
        for f in rec.low:
            mask[f - 1] = "1"
        if d.mask69:
            mask.append("0")
        lines.append(sep.join(mask))
        vals = [f"{rec.frame}.0" if d.decimal_frames else str(rec.frame)]
        if rec.vis is not None:
            vals += [str(rec.vis[0])] if greta else [str(v) for v in rec.vis]
        if rec.expr is not None:
            vals += [str(v) for v in rec.expr]
        for f in sorted(rec.low):
            v = rec.low[f]
            if d.exponent_values and float(v).is_integer() and v != 0:
                vals.append(f"{float(v) / 100!r}e2")
            else:
                vals.append(num(v))
        lines.append(sep.join(vals))
    text = d.line_end.join(lines) + d.line_end
    if d.latin1:
        return text.encode("latin-1")
    data = text.encode("utf-8")
    return b"\xef\xbb\xbf" + data if d.bom else data


def locate(text: str, needle: str, nth: int = 0, offset: int = 0) -> tuple[int, int]:
    """1-based (line, column) of the ``nth`` occurrence of ``needle`` in ``text`` plus ``offset`` characters."""
    pos = -1
    for _ in range(nth + 1):
        pos = text.find(needle, pos + 1)
        if pos < 0:
            raise ValueError(f"{needle!r} not found")
    pos += offset
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, col
