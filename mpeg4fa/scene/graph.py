"""Scene-graph helpers: structural equality (:func:`scenes_equal`) and PROTO expansion (:func:`expand_protos`,
:func:`proto_body`).  Both are iterative (explicit stacks / trampolines): no recursion limit.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import numpy as np

from ..errors import ParseError
from . import nodespec
from .nodes import Node, Scene, SFImage
from .protos import IsRef, ProtoDecl, ScriptInterface, run as _run


# --- equality -------------------------------------------------------------------------------------------
def _plain_equal(x: Any, y: Any) -> bool:
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        if not (isinstance(x, np.ndarray) and isinstance(y, np.ndarray)):
            return False
        return x.shape == y.shape and x.dtype.kind == y.dtype.kind and bool(np.array_equal(x, y))
    if isinstance(x, SFImage) or isinstance(y, SFImage):
        return x == y
    if isinstance(x, IsRef) or isinstance(y, IsRef):
        return isinstance(x, IsRef) and isinstance(y, IsRef) and x.name == y.name
    if type(x) is not type(y):
        return False
    return x == y


class _Eq:
    def __init__(self, names: bool) -> None:
        self.names = names
        self.ab: dict[int, Node] = {}
        self.ba: dict[int, Node] = {}
        self.pairs: list[tuple[Node, Node]] = []

    def pair(self, x: Any, y: Any) -> bool:
        """Queue a node pair (or compare two values); False as soon as a difference is certain."""
        if isinstance(x, Node) or isinstance(y, Node):
            if not (isinstance(x, Node) and isinstance(y, Node)):
                return False
            got = self.ab.get(id(x))
            if got is not None:
                return got is y
            if id(y) in self.ba:
                return False
            self.ab[id(x)] = y
            self.ba[id(y)] = x
            self.pairs.append((x, y))
            return True
        if isinstance(x, list) or isinstance(y, list):
            if not (isinstance(x, list) and isinstance(y, list)) or len(x) != len(y):
                return False
            return all(self.pair(a, b) for a, b in zip(x, y))
        if x is None or y is None:
            return x is None and y is None
        return _plain_equal(x, y)

    def run(self) -> bool:
        while self.pairs:
            x, y = self.pairs.pop()
            if x.type != y.type or (self.names and x.def_name != y.def_name):
                return False
            if not _proto_equal(x.proto, y.proto, self.names):
                return False
            if set(x.fields) != set(y.fields):
                return False
            for k, v in x.fields.items():
                if not self.pair(v, y.fields[k]):
                    return False
        return True


def _spec_equal(a: nodespec.FieldSpec, b: nodespec.FieldSpec, names: bool) -> bool:
    if (a.name, a.type, a.access) != (b.name, b.type, b.access):
        return False
    eq = _Eq(names)
    return eq.pair(a.default, b.default) and eq.run()


def _proto_equal(a: Any, b: Any, names: bool) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if type(a) is not type(b):
        return False
    if set(a.fields) != set(b.fields) or not all(_spec_equal(a.fields[k], b.fields[k], names) for k in a.fields):
        return False
    if isinstance(a, ScriptInterface):
        return True
    if a.name != b.name or a.external != b.external or a.urls != b.urls or a.routes != b.routes:
        return False
    if set(a.protos) != set(b.protos) or not all(_proto_equal(a.protos[k], b.protos[k], names) for k in a.protos):
        return False
    eq = _Eq(names)
    return eq.pair(a.body, b.body) and eq.run()


def scenes_equal(a: Scene, b: Scene, *, names: bool = True) -> bool:
    """Structural equality: same roots, node types, set fields and values (floats bit-exact), same sharing
    structure (a node shared in ``a`` is shared the same way in ``b``), same ROUTEs and PROTOs.
    ``names=False`` ignores DEF names (e.g. writer-generated ``_N1`` names).  Positions are ignored."""
    if a.routes != b.routes:
        return False
    if set(a.protos) != set(b.protos) or not all(_proto_equal(a.protos[k], b.protos[k], names) for k in a.protos):
        return False
    eq = _Eq(names)
    return eq.pair(a.roots, b.roots) and eq.run()


# --- PROTO expansion ---------------------------------------------------------------------------------------
class _Expander:
    """Memoised copy of a node graph with PROTO instances replaced by their expanded bodies."""

    def __init__(self) -> None:
        self.instances: list[Node] = []

    def _check_bounds(self, node: Node, fname: str, value: Any, iface_name: str) -> None:
        """D8/D10 ranges also hold for values that reach a face field through ``IS``."""
        spec = nodespec.NODE_SPECS.get(node.type, {}).get(fname)
        if spec is None or spec.bounds is None or value is None:
            return
        lo, hi = spec.bounds
        arr = np.atleast_1d(np.asarray(value))
        bad = np.flatnonzero((arr < lo) | (arr > hi))
        if not bad.size:
            return
        inst = self.instances[-1] if self.instances else None
        where = inst.where(iface_name) if inst is not None else None
        item = f" item {int(bad[0]) + 1} =" if np.ndim(value) else ""
        msg = (f"{fname}{item} {int(arr[bad[0]])} is outside {lo}..{hi} (through IS {iface_name} of PROTO "
               f"{inst.type if inst is not None else '?'})")
        if where is not None:
            raise ParseError(msg, source=where.source, line=where.line, col=where.col)
        raise ParseError(msg)

    def node(self, n: Node, env: dict[str, Any] | None, memo: dict[int, Node]) -> Generator[Any, Any, Any]:
        got = memo.get(id(n))
        if got is not None:
            return got
        decl = n.proto
        if isinstance(decl, ProtoDecl) and not decl.external:
            values: dict[str, Any] = {}
            for fname, spec in decl.fields.items():
                if not spec.has_value:
                    continue  # eventIn/eventOut: IS-bound events carry no value
                if fname in n.fields:
                    values[fname] = yield self.value(n.fields[fname], env, memo)
                else:
                    values[fname] = yield self.value(nodespec.copy_value(spec.default), None, {})
            self.instances.append(n)
            new = yield self.node(decl.body[0], values, {})
            self.instances.pop()
            if n.def_name:
                new.def_name = n.def_name
            memo[id(n)] = new
            return new
        new = Node(n.type, def_name=n.def_name, pos=n.pos, field_pos=n.field_pos,
                   proto=decl if isinstance(decl, ScriptInterface) or (decl is not None and decl.external)
                   else None)
        new.src = n.src
        memo[id(n)] = new
        for fname, v in n.fields.items():
            if isinstance(v, IsRef):
                if env is None or v.name not in env:
                    continue  # unbound IS (event-only interface field): no value
                new.fields[fname] = env[v.name]
                self._check_bounds(new, fname, env[v.name], v.name)
            else:
                new.fields[fname] = yield self.value(v, env, memo)
        return new

    def value(self, v: Any, env: dict[str, Any] | None, memo: dict[int, Node]) -> Generator[Any, Any, Any]:
        if isinstance(v, Node):
            return (yield self.node(v, env, memo))
        if isinstance(v, list) and v and isinstance(v[0], Node):
            out: list[Node] = []
            for item in v:
                out.append((yield self.node(item, env, memo)))
            return out
        return nodespec.copy_value(v)


def proto_body(node: Node) -> Node:
    """The node a PROTO instance stands for: a copy of the first body node with every ``IS`` field replaced by
    the instance's value (or the interface default), nested PROTO instances expanded too.  A built-in node
    (or an EXTERNPROTO instance) is returned unchanged."""
    if not isinstance(node.proto, ProtoDecl) or node.proto.external:
        return node
    return _run(_Expander().node(node, None, {}))


def expand_protos(scene: Scene) -> Scene:
    """A copy of ``scene`` in which every PROTO instance is replaced by its expanded body (:func:`proto_body`),
    so walkers (decoder, validator) see only built-in nodes (EXTERNPROTO instances stay as they are).  Sharing
    (USE) is preserved; ``defs`` map to the copies; ``protos`` of the result keeps only the EXTERNPROTO
    declarations (still used by their instances), so the result can be written and read back."""
    ex = _Expander()
    memo: dict[int, Node] = {}
    roots = _run(ex.value(list(scene.roots), None, memo)) if scene.roots else []
    defs = {k: memo[id(v)] for k, v in scene.defs.items() if id(v) in memo}
    return Scene(roots=list(roots), source=scene.source, format=scene.format, defs=defs,
                 routes=list(scene.routes), protos={k: v for k, v in scene.protos.items() if v.external},
                 diagnostics=list(scene.diagnostics))
