"""The node-spec table: node type → fields (name, VRML field type, default, access), as data.

One table drives the parser (which fields a node has and how to read their values), the writer, default
filling (:meth:`Node.get <mpeg4fa.scene.nodes.Node.get>`) and range checks.  It covers the 54 VRML97 nodes
(ISO/IEC 14772-1), the MPEG-4 face nodes of MPEG4-FBA.md §5.2 (Face, FDP, FAP, FIT, FaceDefTables,
FaceDefMesh, FaceDefTransform, Viseme, Expression) and OrderedGroup, the BIFS grouping node GPAC's BT
writer uses as the top node.

``FieldSpec.type`` is a VRML field type name (``"MFVec3f"``, ``"SFNode"``...).  For node-valued fields of the
MPEG-4 nodes ``FieldSpec.ndt`` names the BIFS node data type (``"SFFDPNode"``); the parser checks the face NDTs.
``FieldSpec.bounds`` (inclusive ``(lo, hi)``) is checked item by item for SFInt32/MFInt32 fields where a
decision makes a violation a positioned error: fapID 1..68 (D10), the FIT fields (D8), the Viseme and
Expression selects, blends and intensities (D10, D17).

The FAP node's 66 low-level fields (FAPs 3..68, GPAC ``bifs_name``, D17) are SFInt32 with the BIFS default
``+I`` meaning "not transmitted"; it is represented by ``None``: ``FAP_NOT_SET``.  Use ``node.is_set(name)``
to tell transmitted fields.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ._nodetable import BIFS, FACE, VRML97
from .values import SFImage

#: default of the FAP node's low-level fields (BIFS ``+I``, "not set"; D17)
FAP_NOT_SET = None

#: number of float (or int) components per item of each numeric field type
ARITY: dict[str, int] = {
    "SFInt32": 1, "MFInt32": 1, "SFFloat": 1, "MFFloat": 1, "SFTime": 1, "MFTime": 1,
    "SFVec2f": 2, "MFVec2f": 2, "SFVec3f": 3, "MFVec3f": 3, "SFColor": 3, "MFColor": 3,
    "SFRotation": 4, "MFRotation": 4,
}
FIELD_TYPES: frozenset[str] = frozenset(ARITY) | {
    "SFBool", "SFString", "MFString", "SFImage", "SFNode", "MFNode"}
ACCESS: frozenset[str] = frozenset({"field", "exposedField", "eventIn", "eventOut"})


@dataclass(frozen=True)
class FieldSpec:
    """One field of a node interface.  ``default`` is shared: use :func:`default_value` for a fresh copy."""

    name: str
    type: str
    default: Any
    access: str
    ndt: str | None = None
    bounds: tuple[int, int] | None = None

    @property
    def is_mf(self) -> bool:
        return self.type.startswith("MF")

    @property
    def has_value(self) -> bool:
        """Whether the field can be given a value in a node body (fields and exposedFields)."""
        return self.access in ("field", "exposedField")


#: FAP node field aliases accepted unless ``strict_bifs`` (D17): alias → GPAC field name
FAP_FIELD_ALIASES: dict[str, str] = {
    "raise_b_lip_lm": "lower_b_lip_lm",        # FAP 10
    "raise_b_lip_rm": "lower_b_lip_rm",        # FAP 11
    "stretch_l_cornerlip_o": "stretch_l_cornerlip",  # FAP 53
    "stretch_r_cornerlip_o": "stretch_r_cornerlip",  # FAP 54
    "raise_l_cornerlib_o": "raise_l_cornerlip_o",    # FAP 59 (IM1 spelling)
}
#: other per-node field aliases (D17): node type → alias → field name
FIELD_ALIASES: dict[str, dict[str, str]] = {
    "FAP": FAP_FIELD_ALIASES,
    "FDP": {"textureCoords": "textureCoord"},
}

#: the NDTs whose members the parser checks (node-valued fields of face nodes)
FACE_NDTS: dict[str, str] = {
    "SFFAPNode": "FAP", "SFFDPNode": "FDP", "SFFITNode": "FIT", "SFFaceDefTablesNode": "FaceDefTables",
    "SFFaceDefMeshNode": "FaceDefMesh", "SFFaceDefTransformNode": "FaceDefTransform",
    "SFVisemeNode": "Viseme", "SFExpressionNode": "Expression", "SFCoordinateNode": "Coordinate",
    "SFTextureCoordinateNode": "TextureCoordinate",
}

_NUM = re.compile(r"[^\s\[\]]+")
_STR = re.compile(r'"((?:[^"\\]|\\.)*)"')


def parse_default(ftype: str, text: str) -> Any:
    """Convert a default written as VRML text (as in the table above) to the value representation."""
    text = text.strip()
    if ftype in ("SFNode",):
        return None
    if ftype == "MFNode":
        return []
    if ftype == "SFBool":
        return text == "TRUE"
    if ftype == "SFString":
        m = _STR.fullmatch(text)
        return m.group(1) if m else ""
    if ftype == "MFString":
        return [m.group(1) for m in _STR.finditer(text)]
    if ftype == "SFImage":
        w, h, c = (int(t) for t in text.split()[:3])
        return SFImage(w, h, c, np.zeros(0, np.int64))
    if ftype == "SFInt32":
        return None if text in ("", "+I") else int(text)
    nums = [float(t) for t in _NUM.findall(text)]
    n = ARITY[ftype]
    if ftype == "MFInt32":
        return np.array(nums, dtype=np.int64)
    if ftype.startswith("MF"):
        arr = np.array(nums, dtype=np.float64)
        return arr if n == 1 else arr.reshape(-1, n)
    if n == 1:
        return nums[0] if nums else 0.0
    return np.array(nums, dtype=np.float64)


_LINE = re.compile(r"(\w+)\s+(\w+)(?:/(\w+))?\s+(\w+)\s*(.*)")
_BOUNDS = re.compile(r"(.*?)\s*(-?\d+)\.\.(-?\d+)$")


def _load(text: str, table: dict[str, dict[str, FieldSpec]]) -> None:
    node: dict[str, FieldSpec] | None = None
    for raw in text.splitlines():
        if not raw.strip():
            continue
        if not raw[0].isspace():
            name = raw.split()[0]
            node = table.setdefault(name, {})
            rest = raw[len(name):]
            if rest.strip():
                _load(rest, {name: node})
            continue
        assert node is not None
        m = _LINE.fullmatch(raw.strip())
        assert m, raw
        access, ftype, ndt, fname, default = m.groups()
        bounds = None
        b = _BOUNDS.fullmatch(default)
        if b and ftype in ("SFInt32", "MFInt32"):
            default, bounds = b.group(1), (int(b.group(2)), int(b.group(3)))
        node[fname] = FieldSpec(fname, ftype, parse_default(ftype, default), access, ndt, bounds)


def _fap_node() -> dict[str, FieldSpec]:
    from .. import spec

    fields = {"viseme": FieldSpec("viseme", "SFNode", None, "exposedField", "SFVisemeNode"),
              "expression": FieldSpec("expression", "SFNode", None, "exposedField", "SFExpressionNode")}
    for f in spec.faps()[2:]:
        fields[f.bifs_name] = FieldSpec(f.bifs_name, "SFInt32", FAP_NOT_SET, "exposedField")
    return fields


def _build() -> dict[str, dict[str, FieldSpec]]:
    table: dict[str, dict[str, FieldSpec]] = {}
    _load(VRML97, table)
    _load(FACE, table)
    _load(BIFS, table)
    table["FAP"] = _fap_node()
    return dict(sorted(table.items()))


#: node type → field name → FieldSpec (in interface order)
NODE_SPECS: dict[str, dict[str, FieldSpec]] = _build()

#: VRML97 node types (the 54 of ISO/IEC 14772-1)
VRML97_NODES: frozenset[str] = frozenset(n for n in NODE_SPECS if n not in {
    "Face", "FDP", "FAP", "FIT", "FaceDefTables", "FaceDefMesh", "FaceDefTransform", "Viseme", "Expression",
    "OrderedGroup"})
FACE_NODES: tuple[str, ...] = ("Face", "FDP", "FAP", "FIT", "FaceDefTables", "FaceDefMesh",
                               "FaceDefTransform", "Viseme", "Expression")


@lru_cache(maxsize=None)
def fap_field_number(name: str) -> int | None:
    """FAP number (3..68) of a FAP-node field name (GPAC name or D17 alias), else None."""
    from .. import spec

    name = FAP_FIELD_ALIASES.get(name, name)
    for f in spec.faps()[2:]:
        if f.bifs_name == name:
            return f.id
    return None


def interface(node_type: str, proto: Any = None) -> dict[str, FieldSpec]:
    """The field table of a built-in node type or of a PROTO/Script declaration (``proto.fields``)."""
    if proto is not None:
        return proto.fields
    try:
        return NODE_SPECS[node_type]
    except KeyError:
        raise KeyError(f"unknown node type {node_type!r}") from None


def field_spec(node_type: str, field: str, proto: Any = None) -> FieldSpec:
    table = interface(node_type, proto)
    try:
        return table[field]
    except KeyError:
        raise KeyError(f"{node_type} has no field {field!r}") from None


def field_type(node_type: str, field: str, proto: Any = None) -> str:
    """VRML field type name of ``node_type.field`` (e.g. ``"MFVec3f"``); KeyError if unknown."""
    return field_spec(node_type, field, proto).type


def copy_value(value: Any) -> Any:
    """A copy of a field value that shares no mutable state (nodes are shared, as in USE)."""
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, list):
        return list(value)
    if isinstance(value, SFImage):
        return SFImage(value.width, value.height, value.components, value.pixels.copy())
    return value


def default_value(node_type: str, field: str, proto: Any = None) -> Any:
    """A fresh copy of the field's default (KeyError for an unknown node type or field).

    For PROTO instances (``proto`` given) the default comes from the PROTO interface; for the FAP node's
    low-level fields it is ``None`` (+I, not set; D17).
    """
    return copy_value(field_spec(node_type, field, proto).default)


__all__ = ["FieldSpec", "NODE_SPECS", "VRML97_NODES", "FACE_NODES", "FAP_NOT_SET", "FAP_FIELD_ALIASES",
           "FIELD_ALIASES", "FACE_NDTS", "ARITY", "FIELD_TYPES", "default_value", "field_type", "field_spec",
           "interface", "parse_default", "copy_value", "fap_field_number"]
