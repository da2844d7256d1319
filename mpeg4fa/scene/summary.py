"""What ``mpeg4fa info SCENE`` reports: :func:`summary` (a JSON-able dict) and :func:`summary_text`."""

from __future__ import annotations

from typing import Any

import numpy as np

from .graph import expand_protos
from .nodes import Node, Scene, walk_distinct


def _pos(n: Node) -> str | None:
    return f"{n.pos.line}:{n.pos.col}" if n.pos is not None else None


def face_count(coord_index: np.ndarray) -> int:
    """Number of polygons in an IndexedFaceSet coordIndex: runs ended by −1 (a last run without −1 counts)."""
    ci = np.asarray(coord_index).reshape(-1)
    if ci.size == 0:
        return 0
    ends = np.flatnonzero(ci == -1)
    starts = np.concatenate([[0], ends + 1])
    stops = np.concatenate([ends, [ci.size]])
    return int(np.count_nonzero(stops > starts))


def distinct_nodes(scene: Scene) -> list[Node]:
    """Each node reachable from the scene's roots once (:func:`~mpeg4fa.scene.nodes.walk_distinct`)."""
    return walk_distinct(scene.roots)


def summary(scene: Scene) -> dict[str, Any]:
    """Summary of a scene (PROTO instances seen through :func:`~mpeg4fa.scene.expand_protos`).

    Keys: ``source``, ``format``, ``nodes`` (distinct nodes), ``node_types`` (type → count of distinct nodes),
    ``meshes`` (per distinct IndexedFaceSet: def, vertices, faces, position), ``defs`` (DEF names),
    ``transforms`` (count and DEF names), ``faces`` (per Face node: feature points, tables), ``protos``,
    ``routes``, ``warnings`` (reader diagnostics as text).
    """
    ex = expand_protos(scene) if scene.protos else scene
    types: dict[str, int] = {}
    meshes: list[dict[str, Any]] = []
    transforms: list[str | None] = []
    faces: list[dict[str, Any]] = []
    for n in distinct_nodes(ex):
        types[n.type] = types.get(n.type, 0) + 1
        if n.type == "IndexedFaceSet":
            coord = n.get("coord")
            verts = int(len(coord.get("point"))) if coord is not None and coord.type == "Coordinate" else 0
            meshes.append({"def": n.def_name, "vertices": verts, "faces": face_count(n.get("coordIndex")),
                           "position": _pos(n)})
        elif n.type == "Transform":
            transforms.append(n.def_name)
        elif n.type == "Face":
            faces.append(_face_summary(n))
    warnings = [str(d) for d in scene.diagnostics]
    return {
        "source": scene.source,
        "format": scene.format,
        "nodes": sum(types.values()),
        "node_types": dict(sorted(types.items())),
        "meshes": meshes,
        "defs": sorted(scene.defs),
        "transforms": {"count": len(transforms), "defs": [t for t in transforms if t]},
        "faces": faces,
        "protos": sorted(scene.protos),
        "routes": len(scene.routes),
        "warnings": warnings,
    }


def _face_summary(face: Node) -> dict[str, Any]:
    fdp = face.get("fdp")
    out: dict[str, Any] = {"def": face.def_name, "position": _pos(face), "feature_points": 0,
                           "tables": [], "fap_fields": [], "fit": face.get("fit") is not None}
    fap = face.get("fap")
    if fap is not None:
        out["fap_fields"] = [k for k, v in fap.fields.items() if v is not None]
    if fdp is None:
        return out
    fpc = fdp.get("featurePointsCoord")
    if fpc is not None and fpc.type == "Coordinate":
        out["feature_points"] = int(len(fpc.get("point")))
    per: dict[tuple[int, int | None], dict[str, Any]] = {}
    for t in fdp.get("faceDefTables"):
        fap_id = int(t.get("fapID"))
        key = (fap_id, int(t.get("highLevelSelect")) if fap_id in (1, 2) else None)
        entry = per.setdefault(key, {"fapID": key[0], "highLevelSelect": key[1], "tables": 0, "meshes": 0,
                                     "vertices": 0, "transforms": 0})
        entry["tables"] += 1
        for m in t.get("faceDefMesh"):
            entry["meshes"] += 1
            entry["vertices"] += int(len(m.get("coordIndex")))
        entry["transforms"] += len(t.get("faceDefTransform"))
    out["tables"] = [per[k] for k in sorted(per, key=lambda k: (k[0], k[1] or 0))]
    return out


def summary_text(d: dict[str, Any]) -> str:
    """Human-readable form of :func:`summary`."""
    from .. import spec

    lines = [f"{d['source']}: {d['format'].upper()} scene, {d['nodes']} nodes"]
    if d["meshes"]:
        lines.append(f"meshes ({len(d['meshes'])}):")
        for m in d["meshes"]:
            name = m["def"] or "(unnamed)"
            lines.append(f"  {name}: {m['vertices']} vertices, {m['faces']} faces"
                         + (f"  [{m['position']}]" if m["position"] else ""))
    lines.append(f"transforms: {d['transforms']['count']}"
                 + (f" ({', '.join(d['transforms']['defs'])})" if d["transforms"]["defs"] else ""))
    lines.append(f"DEF names ({len(d['defs'])}): {' '.join(d['defs']) if d['defs'] else '-'}")
    if d["protos"]:
        lines.append(f"PROTOs: {' '.join(d['protos'])}")
    if d["routes"]:
        lines.append(f"ROUTEs: {d['routes']}")
    for f in d["faces"]:
        lines.append(f"Face {f['def'] or ''}".rstrip() + (f" [{f['position']}]" if f["position"] else "") + ":")
        lines.append(f"  FDP feature points: {f['feature_points']}")
        if f["fap_fields"]:
            lines.append(f"  FAP node sets: {' '.join(f['fap_fields'])}")
        if f["fit"]:
            lines.append("  FIT: present (parsed, not evaluated; D8)")
        lines.append(f"  FaceDefTables: {sum(t['tables'] for t in f['tables'])}")
        for t in f["tables"]:
            fid = t["fapID"]
            name = spec.fap(fid).name if 1 <= fid <= 68 else "?"
            sel = f" select {t['highLevelSelect']}" if t["highLevelSelect"] is not None else ""
            lines.append(f"    FAP {fid} {name}{sel}: {t['tables']} table(s), {t['meshes']} mesh(es) "
                         f"moving {t['vertices']} vertices, {t['transforms']} transform(s)")
    if not d["faces"]:
        lines.append("no Face node")
    for w in d["warnings"]:
        lines.append(f"warning: {w}")
    return "\n".join(lines)
