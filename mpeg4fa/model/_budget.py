"""Memory estimates of a face model before it is built (issue #29): what PROTO expansion would copy, and the
mesh instances and points the faceSceneGraph holds through USE.  Both refuse with a positioned
:class:`~mpeg4fa.errors.LimitError` naming the totals and :attr:`Limits.memory_budget
<mpeg4fa.limits.Limits.memory_budget>`, before anything is allocated.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from ..errors import LimitError
from ..limits import INSTANCE_BYTES, NODE_BYTES, POINT_BYTES, TARGET_BYTES, Limits
from ..scene.nodes import Node, Scene, SFImage
from ..scene.protos import ProtoDecl


def _value_bytes(v: Any) -> int:
    if isinstance(v, np.ndarray):
        return int(v.nbytes)
    if isinstance(v, SFImage):
        return int(np.asarray(v.pixels).nbytes)
    if isinstance(v, (list, tuple)) and v and not isinstance(v[0], Node):
        return 64 * len(v)
    return 0


def _own(n: Node) -> int:
    return NODE_BYTES + sum(_value_bytes(v) for v in n.fields.values())


def _nodes_in(v: Any) -> list[Node]:
    if isinstance(v, Node):
        return [v]
    if isinstance(v, list):
        return [x for x in v if isinstance(x, Node)]
    return []


def _is_instance(n: Node) -> bool:
    return isinstance(n.proto, ProtoDecl) and not n.proto.external


def _graph(roots: Iterable[Node], body_cost: Callable[[Any], int] | None) -> tuple[int, list[Any]]:
    """(bytes of one copy of the graph below ``roots``, the PROTO declarations its instances use): each node
    once (the expander's memo), an instance's field values and defaults, plus ``body_cost(decl)`` per
    instance (its body is copied per instance)."""
    seen: set[int] = set()
    stack = [n for n in roots if isinstance(n, Node)]
    total = 0
    decls: list[Any] = []
    while stack:
        n = stack.pop()
        if id(n) in seen:
            continue
        seen.add(id(n))
        if _is_instance(n):
            decl = n.proto
            decls.append(decl)
            if body_cost is not None:
                total += body_cost(decl)
            for fname, spec in decl.fields.items():
                v = n.fields.get(fname, spec.default if spec.has_value else None)
                total += _value_bytes(v)
                stack.extend(_nodes_in(v))
            continue
        total += _own(n)
        stack.extend(n.children())
    return total, decls


def check_expansion(scene: Scene, limits: Limits) -> None:
    """Refuse a scene whose PROTO expansion (:func:`mpeg4fa.scene.expand_protos`: one copy of every
    instance's body) would exceed the memory budget."""
    deps: dict[int, list[Any]] = {}
    order: list[Any] = []
    todo = [r for r in scene.roots if isinstance(r, Node)]
    _, top = _graph(todo, None)
    pending = list(top)
    while pending:                                     # every declaration reachable, and what it uses
        d = pending.pop()
        if id(d) in deps:
            continue
        _, used = _graph(d.body[:1], None)
        deps[id(d)] = used
        pending.extend(used)
        order.append(d)
    cost: dict[int, int] = {}
    remaining = list(order)
    while remaining:                                   # bodies only use declarations made before them
        progress = False
        for d in list(remaining):
            if all(id(u) in cost for u in deps[id(d)] if u is not d):
                cost[id(d)] = _graph(d.body[:1], lambda u: cost.get(id(u), 0))[0]
                remaining.remove(d)
                progress = True
        if not progress:                               # pragma: no cover - the parser refuses cycles
            break
    need = _graph(todo, lambda u: cost.get(id(u), 0))[0]
    if need > limits.memory_budget:
        first = next((r for r in todo if _is_instance(r)), todo[0] if todo else None)
        pos = first.pos if first is not None else None
        raise LimitError(f"expanding the PROTO instances would copy about {need} bytes of nodes and values "
                         f"(each instance gets its own copy of the body), more than the memory budget of "
                         f"{limits.memory_budget} bytes (Limits.memory_budget, MPEG4FA_MEMORY_BUDGET)",
                         source=pos.source if pos else scene.source, line=pos.line if pos else None,
                         col=pos.col if pos else None)


def check_instances(roots: list[Node], children: Callable[[Node], list], limits: Limits, source: str,
                    where: Any) -> None:
    """Count the mesh instances and their points below ``roots`` (``children``: what the model walk visits)
    with a memoised DAG walk, and refuse more than the budget holds."""
    memo: dict[int, tuple[int, int]] = {}
    stack: list[tuple[Node, bool]] = [(n, False) for n in roots if isinstance(n, Node)]
    while stack:
        node, done = stack.pop()
        if id(node) in memo:
            continue
        kids = [k for k in children(node) if isinstance(k, Node)]
        if not done:
            stack.append((node, True))
            stack.extend((k, False) for k in kids if id(k) not in memo)
            continue
        if node.type == "IndexedFaceSet":
            coord = node.fields.get("coord")
            pts = coord.fields.get("point") if isinstance(coord, Node) else None
            memo[id(node)] = (1, int(np.size(pts)) // 3 if pts is not None else 0)
        else:
            memo[id(node)] = (sum(memo[id(k)][0] for k in kids), sum(memo[id(k)][1] for k in kids))
    inst = sum(memo[id(n)][0] for n in roots if isinstance(n, Node))
    points = sum(memo[id(n)][1] for n in roots if isinstance(n, Node))
    need = points * POINT_BYTES + inst * INSTANCE_BYTES
    if need > limits.memory_budget:
        raise LimitError(
            f"fdp.faceSceneGraph has {inst} mesh instances with {points} points in all (a USE'd mesh counts once "
            f"per instance); at {POINT_BYTES} bytes a point and {INSTANCE_BYTES} an instance they need about "
            f"{need} bytes, more than the memory budget of {limits.memory_budget} bytes (Limits.memory_budget, "
            f"MPEG4FA_MEMORY_BUDGET)", source=where.source if where else source,
            line=where.line if where else None, col=where.col if where else None)


def check_targets(tables: list, limits: Limits, source: str) -> None:
    """Refuse FaceDefTables whose morph targets (one per interval of each FaceDefMesh: ``TARGET_BYTES`` plus
    24 bytes per vertex) exceed the budget, from the field sizes alone, before any is compiled."""
    need, n_int = 0, 0
    for t in tables:
        if not isinstance(t, Node):
            continue
        for fdm in t.fields.get("faceDefMesh", []):
            if not isinstance(fdm, Node):
                continue
            k = max(int(np.size(fdm.fields.get("intervalBorders", ()))) - 1, 0)
            n_int += k
            need += k * (TARGET_BYTES + 24 * int(np.size(fdm.fields.get("coordIndex", ()))))
    if need > limits.memory_budget:
        first = next((t for t in tables if isinstance(t, Node)), None)
        pos = first.where("faceDefMesh") if first is not None else None
        raise LimitError(f"the FaceDefTables have {n_int} intervals in all; their morph targets need about {need} "
                         f"bytes, more than the memory budget of {limits.memory_budget} bytes "
                         f"(Limits.memory_budget, MPEG4FA_MEMORY_BUDGET)", source=pos.source if pos else source,
                         line=pos.line if pos else None, col=pos.col if pos else None)
