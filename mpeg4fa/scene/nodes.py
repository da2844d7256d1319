"""The scene graph's data model (the contract between parser, writer, decoder, validator and authoring).

A :class:`Scene` holds root :class:`Node` objects.  A node has a ``type`` (``"Transform"``, ``"FaceDefMesh"``,
or a PROTO name), an optional ``def_name``, and ``fields``: only the fields written in the file (or set by
code); :meth:`Node.get` falls back to the node-spec default (``mpeg4fa.scene.nodespec``).  ``USE`` puts the
*same* Python object in a second place, so identity (``is``) is sharing.

Field value representation, by VRML field type:

=================  ===============================================================
SFBool             ``bool``
SFInt32            ``int``
SFFloat, SFTime    ``float``
SFString           ``str``
SFVec2f            ``numpy.ndarray`` (2,) float64
SFVec3f, SFColor   ``numpy.ndarray`` (3,) float64
SFRotation         ``numpy.ndarray`` (4,) float64: axis x, y, z, angle (radians)
SFImage            :class:`SFImage`
SFNode             ``Node`` or ``None`` (NULL)
MFInt32            ``numpy.ndarray`` (n,) int64
MFFloat, MFTime    ``numpy.ndarray`` (n,) float64
MFVec2f            ``numpy.ndarray`` (n, 2) float64
MFVec3f, MFColor   ``numpy.ndarray`` (n, 3) float64
MFRotation         ``numpy.ndarray`` (n, 4) float64
MFString           ``list[str]``
MFNode             ``list[Node]``
=================  ===============================================================

Positions: ``node.pos`` is where the node's type name starts (after any ``DEF name``);
``node.field_pos[name]`` is where the field's value starts (1-based line and column); both are ``None`` for
nodes built in code.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from . import nodespec
from .values import SFImage, SourcePos

__all__ = ["Node", "Route", "Scene", "SFImage", "SourcePos", "walk_distinct"]


_MISSING = object()


class Node:
    """One scene node.  See the module docstring for value types."""

    __slots__ = ("type", "fields", "def_name", "pos", "field_pos", "proto", "src")

    def __init__(self, type: str, fields: dict[str, Any] | None = None, def_name: str | None = None,
                 pos: SourcePos | None = None, field_pos: dict[str, SourcePos] | None = None,
                 proto: Any = None) -> None:
        self.type = type
        self.fields: dict[str, Any] = dict(fields or {})
        self.def_name = def_name
        self.pos = pos
        self.field_pos: dict[str, SourcePos] = dict(field_pos or {})
        #: for PROTO instances: the declaration (set by the parser); None for built-in nodes
        self.proto = proto
        #: the source text the node was read from (``mpeg4fa.scene.lexer.SourceText``; None for built nodes)
        self.src: Any = None

    def get(self, name: str, default: Any = _MISSING) -> Any:
        """The field's value, or the node-spec default when the file does not set it."""
        if name in self.fields:
            return self.fields[name]
        if default is not _MISSING:
            return default
        return nodespec.default_value(self.type, name, proto=self.proto)

    def __getitem__(self, name: str) -> Any:
        return self.get(name)

    def is_set(self, name: str) -> bool:
        return name in self.fields

    def children(self) -> Iterator[Node]:
        """Child nodes in field order (SFNode and MFNode values), as written."""
        for value in self.fields.values():
            if isinstance(value, Node):
                yield value
            elif isinstance(value, list):
                for item in value:
                    if isinstance(item, Node):
                        yield item

    def where(self, field_name: str | None = None) -> SourcePos | None:
        """Position of a field's value (if known) or of the node."""
        if field_name is not None and field_name in self.field_pos:
            return self.field_pos[field_name]
        return self.pos

    def item_where(self, field_name: str, index: int) -> SourcePos | None:
        """Position of item ``index`` (0-based) of an MF field as read from the file: its first number (an
        SFVec3f item's x), string or node.  Falls back to :meth:`where` when the item cannot be located (node
        built in code, value given by IS, index out of range)."""
        value = self.fields.get(field_name)
        if isinstance(value, list) and 0 <= index < len(value) and isinstance(value[index], Node):
            return value[index].pos or self.where(field_name)
        pos = self.field_pos.get(field_name)
        if pos is not None and self.src is not None and index >= 0:
            try:
                ftype = nodespec.field_type(self.type, field_name, self.proto)
            except KeyError:
                ftype = ""
            found = self.src.item_pos(pos, nodespec.ARITY.get(ftype, 1), index)
            if found is not None:
                return found
        return self.where(field_name)

    def __repr__(self) -> str:
        name = f"DEF {self.def_name} " if self.def_name else ""
        return f"<{name}{self.type} {sorted(self.fields)}>"


@dataclass(frozen=True)
class Route:
    """``ROUTE from_node.from_field TO to_node.to_field`` (DEF names)."""

    from_node: str
    from_field: str
    to_node: str
    to_field: str
    pos: SourcePos | None = field(default=None, compare=False)


@dataclass(eq=False)
class Scene:
    """A parsed scene: roots in document order, DEF table, ROUTEs, PROTO declarations.

    ``format`` is ``"vrml"`` or ``"bt"``.  ``defs`` maps each DEF name to the node last DEF'd with it.
    ``protos`` maps PROTO/EXTERNPROTO names to ``mpeg4fa.scene.ProtoDecl``; ``diagnostics`` holds the
    reader's warnings (e.g. skipped BT command blocks).
    """

    roots: list[Node]
    source: str = "<string>"
    format: str = "vrml"
    defs: dict[str, Node] = field(default_factory=dict)
    routes: list[Route] = field(default_factory=list)
    protos: dict[str, Any] = field(default_factory=dict)
    #: positioned warnings/notes collected while reading (``mpeg4fa.errors.Diagnostic``)
    diagnostics: list[Any] = field(default_factory=list)

    def walk(self) -> Iterator[Node]:
        """Every node reachable from the roots, depth-first in document order; a shared (USE'd) node is
        visited each time it appears.  Iterative: no recursion limit."""
        stack: list[Iterator[Node]] = [iter(self.roots)]
        while stack:
            try:
                node = next(stack[-1])
            except StopIteration:
                stack.pop()
                continue
            yield node
            stack.append(node.children())

    def find(self, type: str) -> list[Node]:
        """Distinct nodes of ``type`` in first-visit order."""
        seen: set[int] = set()
        out = []
        for n in self.walk():
            if n.type == type and id(n) not in seen:
                seen.add(id(n))
                out.append(n)
        return out


def walk_distinct(roots: list[Node]) -> list[Node]:
    """Each node reachable from ``roots`` once, in first-visit depth-first document order (a shared subtree is
    not walked again, so instancing costs nothing here)."""
    seen: set[int] = set()
    out: list[Node] = []
    stack = list(reversed(roots))
    while stack:
        n = stack.pop()
        if id(n) in seen:
            continue
        seen.add(id(n))
        out.append(n)
        stack.extend(reversed(list(n.children())))
    return out
