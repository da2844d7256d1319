"""Node-type sweep inputs (issue #29, D18): every SFNode/MFNode field of every built-in node type, given nodes
outside its node data type inline, by ``USE`` and through a PROTO ``IS``.

Used by ``tests/test_bifs.py`` and available to fuzz campaigns: every text must parse with at most a positioned
BIF001 warning (D18 rule 1) or raise a positioned :class:`~mpeg4fa.errors.ParseError` — never another exception.
"""

from __future__ import annotations

from collections.abc import Iterator

from . import ndt, nodespec

#: node types tried in each field (those outside the field's NDT are used)
CANDIDATES = ("Coordinate", "TextureCoordinate", "IndexedFaceSet", "Group", "Material", "FDP", "Face",
              "FaceDefMesh", "Shape", "Transform")

HEADER = "#VRML V2.0 utf8\n"


def wrong_types(owner: str, field: str, limit: int = 3) -> list[str]:
    """Up to ``limit`` candidate node types outside the NDT of ``owner.field``."""
    want = ndt.field_ndt(owner, field)
    return [t for t in CANDIDATES if want not in ndt.ndts_of(t)][:limit]


def sweep(limit: int = 3) -> Iterator[tuple[str, str, str, str, str]]:
    """(owner, field, wrong node type, how, VRML text) with ``how`` in ``"inline"``, ``"use"``, ``"is"``."""
    for (owner, field), _ in sorted(ndt.field_ndts().items()):
        spec = nodespec.NODE_SPECS[owner][field]
        if not spec.has_value:
            continue
        mf = spec.type == "MFNode"
        for wrong in wrong_types(owner, field, limit):
            value = f"{wrong} {{ }}"

            def put(v: str) -> str:
                return f"[ {v} ]" if mf else v

            yield owner, field, wrong, "inline", HEADER + f"{owner} {{ {field} {put(value)} }}\n"
            yield owner, field, wrong, "use", HEADER + f"DEF W {value}\n{owner} {{ {field} {put('USE W')} }}\n"
            empty = "[ ]" if mf else "NULL"
            yield owner, field, wrong, "is", (HEADER + f"PROTO P [ field {spec.type} v {empty} ] "
                                              f"{{ {owner} {{ {field} IS v }} }}\nP {{ v {put(value)} }}\n")


__all__ = ["CANDIDATES", "wrong_types", "sweep"]
