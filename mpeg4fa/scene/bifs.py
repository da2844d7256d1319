"""The BIFS-typed form of a scene (DECISIONS.md D18 rule 3): :func:`to_bifs`.

What GPAC's MP4Box loads and encodes:

- every ``FaceDefMesh.faceSceneGraphNode`` names the **Shape** whose geometry is the IndexedFaceSet it moves
  (form (b) of D18 rule 2; it decodes exactly as the IndexedFaceSet form);
- a geometry node placed directly in an SF3DNode field (``children``, ``faceSceneGraph``, ...) is wrapped in a
  Shape, so that every node field holds its node data type (D18 rule 1);
- in BIFS text (BT) exactly one top-level node, an SFTopNode: several top nodes (or one that is not a Group or
  OrderedGroup, e.g. a Face) are put in one ``OrderedGroup`` (``WorldInfo`` inside it).

The input scene is not changed: the result is a copy that shares the input's field values (arrays, strings)
but not its nodes.  PROTO bodies are kept as they are.
"""

from __future__ import annotations

from . import ndt as _ndt
from .nodes import Node, Scene, walk_distinct


def _copy_graph(roots: list[Node]) -> tuple[list[Node], dict[int, Node]]:
    """Copies of the nodes reachable from ``roots`` (sharing kept; field values other than nodes shared)."""
    memo: dict[int, Node] = {}
    order: list[Node] = []
    stack = list(roots)
    while stack:
        n = stack.pop()
        if id(n) in memo:
            continue
        c = Node(n.type, dict(n.fields), def_name=n.def_name, pos=n.pos, field_pos=n.field_pos, proto=n.proto)
        c.src = n.src
        memo[id(n)] = c
        order.append(n)
        stack.extend(n.children())
    for n in order:
        c = memo[id(n)]
        for k, v in c.fields.items():
            if isinstance(v, Node):
                c.fields[k] = memo[id(v)]
            elif isinstance(v, list) and v and isinstance(v[0], Node):
                c.fields[k] = [memo[id(x)] if isinstance(x, Node) else x for x in v]
    return [memo[id(r)] for r in roots], memo


def _fresh_name(base: str, taken: set[str]) -> str:
    name, k = base, 1
    while name in taken:
        k += 1
        name = f"{base}{k}"
    taken.add(name)
    return name


def _wrap_geometry(nodes: list[Node], taken: set[str]) -> dict[int, Node]:
    """Wrap geometry nodes that sit directly in SF3DNode fields in a Shape (one Shape per geometry node, shared
    by all the places that held it).  Returns geometry id → its Shape for the wrapped ones."""
    shapes: dict[int, Node] = {}

    def shape_of(g: Node) -> Node:
        s = shapes.get(id(g))
        if s is None:
            name = _fresh_name(g.def_name + "Shape", taken) if g.def_name else None
            s = Node("Shape", {"geometry": g}, def_name=name)
            shapes[id(g)] = s
        return s

    for n in nodes:
        if n.proto is not None:
            continue
        for k, v in n.fields.items():
            if _ndt.field_ndt(n.type, k) != "SF3DNode" or (n.type, k) in _TARGET_FIELDS:
                continue
            if isinstance(v, Node) and _is_geometry(v):
                n.fields[k] = shape_of(v)
            elif isinstance(v, list):
                n.fields[k] = [shape_of(x) if isinstance(x, Node) and _is_geometry(x) else x for x in v]
    return shapes


_TARGET_FIELDS = {("FaceDefMesh", "faceSceneGraphNode"), ("FaceDefTransform", "faceSceneGraphNode")}


def _is_geometry(n: Node) -> bool:
    return n.proto is None and "SFGeometryNode" in _ndt.ndts_of(n.type)


def to_bifs(scene: Scene, format: str | None = None) -> Scene:
    """A copy of ``scene`` in the BIFS-typed form of D18 rule 3 (see the module docstring).

    ``format``: ``"bt"`` also puts the top level in one OrderedGroup (unless it already is one Group or
    OrderedGroup); ``"vrml"`` keeps VRML97's several top nodes; None: the scene's own format.
    """
    fmt = format or scene.format
    roots, memo = _copy_graph(list(scene.roots))
    nodes = walk_distinct(roots)
    taken = {n.def_name for n in nodes if n.def_name} | set(scene.defs)
    wrapped = _wrap_geometry(nodes, taken)
    # the first Shape (document order) whose geometry is each IndexedFaceSet
    shape_of: dict[int, Node] = {}
    for n in walk_distinct(roots):
        g = n.fields.get("geometry") if n.type == "Shape" and n.proto is None else None
        if isinstance(g, Node) and id(g) not in shape_of:
            shape_of[id(g)] = n
    for n in nodes:
        if n.type != "FaceDefMesh" or n.proto is not None:
            continue
        target = n.fields.get("faceSceneGraphNode")
        if isinstance(target, Node) and target.type == "IndexedFaceSet" and target.proto is None:
            shape = shape_of.get(id(target)) or wrapped.get(id(target))
            if shape is not None:
                if shape.def_name is None and target.def_name:
                    shape.def_name = _fresh_name(target.def_name + "Shape", taken)
                n.fields["faceSceneGraphNode"] = shape
    if fmt == "bt" and (len(roots) != 1 or "SFTopNode" not in _ndt.ndts_of(roots[0].type)
                        or roots[0].proto is not None):
        roots = [Node("OrderedGroup", {"children": roots})] if roots else []
    defs = {k: memo.get(id(v), v) for k, v in scene.defs.items()}
    return Scene(roots=roots, source=scene.source, format=fmt, defs=defs, routes=list(scene.routes),
                 protos=dict(scene.protos), diagnostics=list(scene.diagnostics))


def is_bifs_typed(scene: Scene, format: str | None = None) -> bool:
    """Whether :func:`to_bifs` would leave ``scene`` as it is (structure only)."""
    from .graph import scenes_equal

    return scenes_equal(scene, to_bifs(scene, format))


__all__ = ["to_bifs", "is_bifs_typed"]
