"""BIFS node data types (NDT) of version 1, as data (DECISIONS.md D18).

BIFS types every node-valued field: ``Shape.geometry`` takes an *SFGeometryNode*, ``Transform.children`` an
*MF3DNode* (a list of SF3DNode), ``FaceDefMesh.faceSceneGraphNode`` an *SF3DNode*, and a BT file has one top
node of type *SFTopNode*.  Two package-data tables beside the node-spec table hold the facts (GPAC's
``bifs_tables.h`` and node table, for the node types mpeg4fa knows):

- ``bifs_ndt_nodes.csv``: NDT, code width in bits, 1-based node code, node type (:data:`NODE_CODES`);
- ``bifs_ndt_fields.csv``: node type, field, NDT of every SFNode/MFNode field (:data:`FIELD_NDTS`).

:func:`check` classifies a node placed in a field:

- ``None``: the node belongs to the field's NDT (or the field has none, e.g. a PROTO's own field);
- ``"warning"`` (D18 rule 1): a node VRML97 tools write and mpeg4fa reads, but BIFS refuses — any node in an
  SF3DNode/SF2DNode/SFTopNode/SFWorldNode/SFAudioNode field (an IndexedFaceSet as
  ``FaceDefMesh.faceSceneGraphNode`` or directly in ``children``);  an error with ``strict_bifs``;
- ``"error"``: a node of the wrong kind for a field that names one kind of node (a TextureCoordinate as
  ``coord``, a Group as ``faceDefMesh``, a Transform as ``geometry``): always an error (issue #29), because
  VRML97 refuses it too and the decoder would read the wrong data.
"""

from __future__ import annotations

import csv
import importlib.resources as ir
from functools import lru_cache

#: NDTs whose violations are D18 rule-1 warnings (VRML97 allows such nodes or mpeg4fa reads them)
SOFT_NDTS: frozenset[str] = frozenset({"SF3DNode", "SF2DNode", "SFTopNode", "SFWorldNode", "SFAudioNode"})

#: the validate code of an NDT finding (D18)
CODE = "BIF001"


def _rows(name: str) -> list[dict[str, str]]:
    text = (ir.files(__package__) / name).read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    return list(csv.DictReader(lines))


@lru_cache(maxsize=None)
def _tables() -> tuple[dict[str, dict[str, int]], dict[str, int], dict[tuple[str, str], str]]:
    codes: dict[str, dict[str, int]] = {}
    bits: dict[str, int] = {}
    for r in _rows("bifs_ndt_nodes.csv"):
        codes.setdefault(r["node"], {})[r["ndt"]] = int(r["code"])
        bits[r["ndt"]] = int(r["bits"])
    fields = {(r["node"], r["field"]): r["ndt"] for r in _rows("bifs_ndt_fields.csv")}
    return codes, bits, fields


def node_codes() -> dict[str, dict[str, int]]:
    """node type → {NDT: 1-based BIFS v1 node code} for every node type mpeg4fa knows."""
    return _tables()[0]


def ndt_bits() -> dict[str, int]:
    """NDT → width in bits of a node code of that NDT (BIFS v1)."""
    return _tables()[1]


def field_ndts() -> dict[tuple[str, str], str]:
    """(node type, field) → the SF NDT of that SFNode/MFNode field."""
    return _tables()[2]


@lru_cache(maxsize=512)
def ndts_of(node_type: str) -> frozenset[str]:
    """The NDTs ``node_type`` belongs to (empty for a type BIFS v1 does not have)."""
    return frozenset(node_codes().get(node_type, {}))


def members(ndt: str) -> list[str]:
    """The node types mpeg4fa knows that belong to ``ndt``, in code order."""
    found = [(c[ndt], n) for n, c in node_codes().items() if ndt in c]
    return [n for _, n in sorted(found)]


def field_ndt(node_type: str, field: str) -> str | None:
    """SF NDT of built-in ``node_type.field`` (``"SF3DNode"``), or None when the field has none."""
    return field_ndts().get((node_type, field))


def sample_type(owner: str, field: str) -> str:
    """A node type allowed in built-in ``owner.field`` (Group where it may hold one), for generated scenes."""
    ndt = field_ndt(owner, field)
    if ndt is None or "Group" in members(ndt):
        return "Group"
    return members(ndt)[0]


def mf(ndt: str) -> str:
    """``SF3DNode`` → ``MF3DNode`` (the name of an MFNode field's type)."""
    return "MF" + ndt[2:]


@lru_cache(maxsize=4096)
def check(owner: str, field: str, node_type: str) -> tuple[str, str] | None:
    """Is a node of ``node_type`` allowed in built-in ``owner.field``?  None if so, else (severity, message)
    with severity ``"warning"`` (D18 rule 1; an error under strict_bifs) or ``"error"`` (see the module
    docstring).  The warning text is D18's: ``IndexedFaceSet is not an SF3DNode
    (FaceDefMesh.faceSceneGraphNode; write the Shape)``."""
    ndt = field_ndt(owner, field)
    if ndt is None or ndt in ndts_of(node_type):
        return None
    if ndt in SOFT_NDTS:
        hint = "; write the Shape" if "SFGeometryNode" in ndts_of(node_type) and ndt == "SF3DNode" else ""
        return "warning", f"{node_type} is not an {ndt} ({owner}.{field}{hint})"
    kinds = members(ndt)
    if len(kinds) == 1:
        return "error", f"{owner}.{field} needs a {kinds[0]} node, found {node_type}"
    return "error", f"{owner}.{field} needs an {ndt} node ({', '.join(kinds)}), found {node_type}"


__all__ = ["SOFT_NDTS", "CODE", "node_codes", "ndt_bits", "field_ndts", "ndts_of", "members", "field_ndt",
           "mf", "check", "sample_type"]
