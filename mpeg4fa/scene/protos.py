"""PROTO and Script interfaces of a parsed scene (:class:`ProtoDecl`, :class:`ScriptInterface`, the
``IS`` reference :class:`IsRef`) and the generator trampoline :func:`run` that the parser and the writer
share (nesting bounded by ``Limits.max_depth``, never by Python's recursion limit)."""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any

from . import nodespec
from .nodes import Node, Route
from .nodespec import FieldSpec
from .values import SourcePos


@dataclass(frozen=True)
class IsRef:
    """A field value ``IS name`` inside a PROTO body: bound to the PROTO interface field ``name``."""

    name: str
    pos: SourcePos | None = field(default=None, compare=False)


@dataclass(eq=False)
class ProtoDecl:
    """A PROTO or EXTERNPROTO declaration.

    ``fields``: the interface (FieldSpec per name; EXTERNPROTO defaults are the type's empty value);
    ``body``: the body's nodes (the first one is the instance's real node), with :class:`IsRef` values
    where the body says ``IS``; ``routes``, ``protos``, ``defs``: the body's own namespace.
    """

    name: str
    fields: dict[str, FieldSpec]
    body: list[Node] = field(default_factory=list)
    routes: list[Route] = field(default_factory=list)
    protos: dict[str, ProtoDecl] = field(default_factory=dict)
    defs: dict[str, Node] = field(default_factory=dict)
    external: bool = False
    urls: list[str] = field(default_factory=list)
    pos: SourcePos | None = None
    #: interface field → the built-in (node type, field) pairs its value reaches through ``IS`` (nested PROTOs
    #: followed), so that node types are checked on instance values too (D18, issue #29)
    bindings: dict[str, list[tuple[str, str]]] = field(default_factory=dict)

    def base_type(self) -> str | None:
        """Node type of the first body node, seen through nested PROTOs (None for EXTERNPROTO)."""
        seen = 0
        decl: ProtoDecl | None = self
        while decl is not None and not decl.external and decl.body and seen < 100:
            first = decl.body[0]
            if first.proto is None or not isinstance(first.proto, ProtoDecl):
                return first.type
            decl, seen = first.proto, seen + 1
        return None


@dataclass(eq=False)
class ScriptInterface:
    """Interface of a Script node that declares its own fields (Script's built-in fields included)."""

    fields: dict[str, FieldSpec]


_TYPE_DEFAULTS = {
    "SFBool": "FALSE", "SFInt32": "0", "SFFloat": "0", "SFTime": "0", "SFString": '""', "SFVec2f": "0 0",
    "SFVec3f": "0 0 0", "SFColor": "0 0 0", "SFRotation": "0 0 1 0", "SFImage": "0 0 0", "SFNode": "NULL",
}


def empty_default(ftype: str) -> Any:
    return nodespec.parse_default(ftype, _TYPE_DEFAULTS.get(ftype, "[]"))


def run(gen: Generator) -> Any:
    """Trampoline: run a generator that yields sub-generators (calls) and returns a value."""
    stack = [gen]
    value: Any = None
    while stack:
        try:
            sub = stack[-1].send(value)
        except StopIteration as stop:
            stack.pop()
            value = stop.value
            continue
        stack.append(sub)
        value = None
    return value
