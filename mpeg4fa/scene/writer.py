"""Canonical VRML97 / BT writer: :func:`write` (text) and :func:`save` (file, atomic, deterministic gzip).

Output rules:
- a node that appears more than once (shared by USE) or has a DEF name is written ``DEF name`` the first
  time and ``USE name`` afterwards; a shared node without a name gets ``_N1``, ``_N2``, ... (names not used
  in the scene); a name clash that would make a later USE bind to another node is resolved the same way;
- only fields that are set (``node.fields``) are written, in interface order (canonical; FDP's
  faceDefTables before faceSceneGraph as in MPEG4-FBA.md §5.2); FAP fields use the GPAC names;
- floats are written with ``repr`` (shortest text that reads back bit-exactly), minus a trailing ``.0``;
  integers as integers; non-finite values are refused (D10);
- PROTO/EXTERNPROTO declarations are written first, then the roots, then the ROUTEs;
- ``bifs=True`` (the default, D18 rule 3) writes the BIFS-typed form of :func:`mpeg4fa.scene.bifs.to_bifs`:
  FaceDefMesh targets as Shapes, geometry in SF3DNode fields wrapped in a Shape, and in BT one OrderedGroup
  at the top; ``bifs=False`` writes the scene exactly as it is (``parse(write(s, bifs=False))`` equals ``s``).
"""

from __future__ import annotations

import gzip
import io
import math
import os
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_open
from ..errors import ValidationError
from . import nodespec
from .lexer import escape
from .nodes import Node, Scene, SFImage
from .protos import IsRef, ProtoDecl, ScriptInterface, run as _run

_INDENT = "  "
_ROWS_PER_LINE = {1: 20, 2: 8, 3: 6, 4: 4}


def fmt_float(x: float) -> str:
    """Shortest decimal that reads back to the same float64; integral values without '.0'."""
    if not math.isfinite(x):
        raise ValidationError(f"non-finite value {x!r} cannot be written (D10)")
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


def _fmt_array(a: np.ndarray, is_int: bool, arity: int, indent: str) -> str:
    flat = np.asarray(a).reshape(-1)
    if is_int:
        ints = flat.astype(np.int64)
        if ints.size and (ints.min() < -2 ** 31 or ints.max() > 2 ** 31 - 1):
            raise ValidationError("MFInt32 value outside the 32-bit range cannot be written")
        toks = [str(v) for v in ints.tolist()]
    else:
        if flat.size and not np.isfinite(flat).all():
            raise ValidationError("non-finite value in a numeric field cannot be written (D10)")
        toks = [s[:-2] if s.endswith(".0") else s for s in map(repr, flat.astype(np.float64).tolist())]
    if not toks:
        return "[]"
    if arity == 1:
        rows = toks
    else:
        rows = [" ".join(toks[i:i + arity]) for i in range(0, len(toks), arity)]
    per = _ROWS_PER_LINE.get(arity, 4)
    joiner = " " if arity == 1 else ", "
    if len(rows) <= per:
        return "[ " + joiner.join(rows) + " ]"
    lines = [joiner.join(rows[i:i + per]) for i in range(0, len(rows), per)]
    sep = ",\n" + indent + _INDENT
    return "[\n" + indent + _INDENT + sep.join(lines) + "\n" + indent + "]"


class _Namer:
    """DEF/USE naming for one namespace (the file, or one PROTO body)."""

    def __init__(self, roots: list[Node]) -> None:
        self.remaining: dict[int, int] = {}
        names: set[str] = set()
        stack: list[Any] = list(reversed(roots))
        while stack:
            n = stack.pop()
            k = self.remaining.get(id(n), 0)
            self.remaining[id(n)] = k + 1
            if n.def_name:
                names.add(n.def_name)
            if k == 0:
                kids = list(_node_children(n))
                stack.extend(reversed(kids))
        self.taken = names
        self.bound: dict[str, int] = {}
        self.name_of: dict[int, str] = {}
        self.counter = 0

    def fresh(self) -> str:
        while True:
            self.counter += 1
            name = f"_N{self.counter}"
            if name not in self.taken:
                self.taken.add(name)
                return name

    def visit(self, n: Node) -> tuple[str, str | None]:
        """('use', name) or ('def', name or None) for the next emission of ``n``."""
        key = id(n)
        self.remaining[key] = self.remaining.get(key, 1) - 1
        if key in self.name_of:
            return "use", self.name_of[key]
        name = n.def_name
        shared = self.remaining[key] > 0
        if name is None and not shared:
            return "def", None
        if name is None:
            name = self.fresh()
        else:
            other = self.bound.get(name)
            if other is not None and other != key and self.remaining.get(other, 0) > 0:
                name = self.fresh()
        self.bound[name] = key
        self.name_of[key] = name
        return "def", name


def _node_children(n: Node):
    """Child nodes, including those behind Script/PROTO fields (IsRef values have none)."""
    return n.children()


def _iface(n: Node) -> dict[str, nodespec.FieldSpec]:
    if n.proto is not None:
        return n.proto.fields
    spec = nodespec.NODE_SPECS.get(n.type)
    if spec is None:
        raise ValidationError(f"cannot write node of unknown type {n.type!r}")
    return spec


class _Writer:
    def __init__(self, fmt: str) -> None:
        self.fmt = fmt
        self.out: list[str] = []

    def value(self, spec: nodespec.FieldSpec, v: Any, indent: str, namer: _Namer, owner: Node) -> Generator[Any, Any, Any]:
        t = spec.type
        out = self.out
        if isinstance(v, IsRef):
            out.append("IS " + v.name)
            return
        if t == "SFNode":
            if v is None:
                out.append("NULL")
            else:
                yield self.node(v, indent, namer)
            return
        if t == "MFNode":
            if not v:
                out.append("[]")
                return
            out.append("[\n")
            for child in v:
                out.append(indent + _INDENT)
                yield self.node(child, indent + _INDENT, namer)
                out.append("\n")
            out.append(indent + "]")
            return
        out.append(format_plain(t, v, indent, f"{owner.type}.{spec.name}"))

    def node(self, n: Node, indent: str, namer: _Namer) -> Generator[Any, Any, Any]:
        if not isinstance(n, Node):
            raise ValidationError(f"expected a Node, found {type(n).__name__}")
        out = self.out
        kind, name = namer.visit(n)
        if kind == "use":
            out.append(f"USE {name}")
            return
        if name:
            out.append(f"DEF {name} ")
        out.append(n.type + " {\n")
        iface = _iface(n)
        inner = indent + _INDENT
        if isinstance(n.proto, ScriptInterface):
            builtin = nodespec.NODE_SPECS["Script"]
            for fname, spec in n.proto.fields.items():
                if fname in builtin:
                    continue
                out.append(f"{inner}{spec.access} {spec.type} {fname}")
                if fname in n.fields:
                    out.append(" ")
                    yield self.value(spec, n.fields[fname], inner, namer, n)
                elif spec.access == "field":
                    out.append(" ")
                    yield self.value(spec, spec.default, inner, namer, n)
                out.append("\n")
        unknown = [f for f in n.fields if f not in iface]
        if unknown:
            raise ValidationError(f"{n.type} has no field {unknown[0]!r}")
        for fname, spec in iface.items():  # interface order: canonical, whatever order the fields were set in
            if fname not in n.fields:
                continue
            v = n.fields[fname]
            if isinstance(n.proto, ScriptInterface) and fname not in nodespec.NODE_SPECS["Script"]:
                continue
            if v is None and spec.type != "SFNode":
                continue  # e.g. a FAP field set back to "not transmitted" (D17)
            out.append(f"{inner}{fname} ")
            yield self.value(spec, v, inner, namer, n)
            out.append("\n")
        out.append(indent + "}")

    def proto(self, decl: ProtoDecl, indent: str, namer: _Namer) -> Generator[Any, Any, Any]:
        out = self.out
        kw = "EXTERNPROTO" if decl.external else "PROTO"
        out.append(f"{indent}{kw} {decl.name} [\n")
        for fname, spec in decl.fields.items():
            out.append(f"{indent}{_INDENT}{spec.access} {spec.type} {fname}")
            if not decl.external and spec.access in ("field", "exposedField"):
                out.append(" ")
                yield self.value(spec, spec.default, indent + _INDENT, namer, Node(decl.name))
            out.append("\n")
        out.append(indent + "]")
        if decl.external:
            out.append(" " + format_plain("MFString", decl.urls, indent, decl.name) + "\n")
            return
        out.append(" {\n")
        body_namer = _Namer(decl.body)
        yield self.statements(decl.protos, decl.body, decl.routes, indent + _INDENT, body_namer)
        out.append(indent + "}\n")

    def statements(self, protos: dict, roots: list[Node], routes: list, indent: str, namer: _Namer) -> Generator[Any, Any, Any]:
        out = self.out
        for decl in protos.values():
            yield self.proto(decl, indent, namer)
        for r in roots:
            out.append(indent)
            yield self.node(r, indent, namer)
            out.append("\n")
        for rt in routes:
            out.append(f"{indent}ROUTE {rt.from_node}.{rt.from_field} TO {rt.to_node}.{rt.to_field}\n")


def format_plain(t: str, v: Any, indent: str = "", what: str = "") -> str:
    """Text of a non-node field value of VRML type ``t`` (ValidationError for a value of the wrong kind)."""
    try:
        return _format_plain(t, v, indent, what)
    except (TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, ValidationError):
            raise
        raise ValidationError(f"{what}: cannot write {type(v).__name__} value as {t} ({exc})") from None


def _format_plain(t: str, v: Any, indent: str, what: str) -> str:
    if t == "SFBool":
        if not isinstance(v, (bool, np.bool_)):
            raise ValidationError(f"{what}: SFBool value must be a bool, not {type(v).__name__}")
        return "TRUE" if v else "FALSE"
    if t == "SFString":
        if not isinstance(v, str):
            raise ValidationError(f"{what}: SFString value must be a str, not {type(v).__name__}")
        return escape(v)
    if t == "MFString":
        if isinstance(v, str) or not all(isinstance(x, str) for x in v):
            raise ValidationError(f"{what}: MFString value must be a list of str")
        items = [escape(s) for s in v]
        return "[ " + " ".join(items) + " ]" if items else "[]"
    if t == "SFInt32":
        if isinstance(v, (bool, float)) or int(v) != v or not -2 ** 31 <= int(v) < 2 ** 31:
            raise ValidationError(f"{what}: SFInt32 value must be a 32-bit integer, not {v!r}")
        return str(int(v))
    if t in ("SFFloat", "SFTime"):
        return fmt_float(float(v))
    if t == "SFImage":
        if not isinstance(v, SFImage):
            raise ValidationError(f"{what}: SFImage value expected")
        px = " ".join(str(int(p)) for p in np.asarray(v.pixels).tolist())
        return f"{v.width} {v.height} {v.components}" + (" " + px if px else "")
    n = nodespec.ARITY.get(t)
    if n is None:
        raise ValidationError(f"{what}: cannot write field type {t}")
    if t.startswith("SF"):
        arr = np.asarray(v, dtype=np.float64).reshape(-1)
        if arr.size != n:
            raise ValidationError(f"{what}: {t} needs {n} numbers, has {arr.size}")
        return " ".join(fmt_float(x) for x in arr.tolist())
    arr = np.asarray(v)
    if arr.dtype.kind not in "iuf" or (t == "MFInt32" and arr.dtype.kind == "f"
                                       and not np.array_equal(arr, np.round(arr))):
        raise ValidationError(f"{what}: {t} value must be numeric{' integers' if t == 'MFInt32' else ''}")
    if n > 1 and arr.size % n:
        raise ValidationError(f"{what}: {t} needs a multiple of {n} numbers, has {arr.size}")
    return _fmt_array(arr, t == "MFInt32", n, indent)


def write(scene: Scene, format: str = "vrml", *, bifs: bool = True) -> str:
    """Scene → canonical VRML97 (``"vrml"``, with the ``#VRML V2.0 utf8`` header) or BT (``"bt"``) text.

    ``bifs=True`` (default): the BIFS-typed form of D18 rule 3 (:func:`~mpeg4fa.scene.bifs.to_bifs`), which
    decodes exactly as the input; ``bifs=False``: the scene as it is, and ``parse(write(s, bifs=False))``
    equals ``s`` (:func:`mpeg4fa.scene.scenes_equal`).  Iterative: any nesting depth.
    """
    if format not in ("vrml", "bt"):
        raise ValidationError(f"unknown scene output format {format!r} (expected 'vrml' or 'bt')")
    if bifs:
        from .bifs import to_bifs

        scene = to_bifs(scene, format)
    w = _Writer(format)
    if format == "vrml":
        w.out.append("#VRML V2.0 utf8\n")
    _run(w.statements(scene.protos, scene.roots, scene.routes, "", _Namer(scene.roots)))
    return "".join(w.out)


def format_for_path(path: str | os.PathLike) -> tuple[str, bool]:
    """(format, gzip) from a file name: ``.wrl``/``.wrl.gz``/``.wrz`` → vrml, ``.bt`` → bt."""
    name = Path(path).name.lower()
    gz = name.endswith(".gz") or name.endswith(".wrz")
    base = name[:-3] if name.endswith(".gz") else name
    if base.endswith(".bt"):
        return "bt", gz
    if base.endswith(".wrl") or name.endswith(".wrz"):
        return "vrml", gz
    raise ValidationError(f"{path}: cannot tell the scene format from the suffix (use .wrl, .wrl.gz or .bt, "
                          "or pass format=)")


def save(scene: Scene, path: str | os.PathLike, format: str | None = None, *, bifs: bool = True) -> None:
    """Write ``scene`` to ``path`` atomically (``mpeg4fa._io``); ``.gz`` output has mtime 0 (deterministic).
    ``bifs`` as :func:`write` (default: the BIFS-typed form, D18)."""
    fmt, gz = format_for_path(path) if format is None else (format, str(path).lower().endswith(".gz"))
    text = write(scene, fmt, bifs=bifs)
    data = text.encode("utf-8")
    with atomic_open(path, "wb") as f:
        if gz:
            buf = io.BytesIO()
            with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0) as g:
                g.write(data)
            f.write(buf.getvalue())
        else:
            f.write(data)
