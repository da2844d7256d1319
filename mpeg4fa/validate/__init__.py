"""Model-authoring validation: every finding has a stable code (``codes.CODES``), a severity, a position and a
message.  ``validate(path_or_scene, stream=...)`` runs all checks and returns the findings, sorted by position.

Order: the scene parses (SYN001) → Face/FDP present (SYN002) → feature points and FAPU (FDP*) → FaceDefTables
layout (TAB*) → coverage (COV*) → mesh sanity (MSH*) → if the model compiles: motion at the FAP extremes (MOT*)
→ with a stream: what it uses and its values (STR*).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import Mpeg4faError, ParseError
from .codes import CODES, Code
from .findings import Collector, Finding

__all__ = ["validate", "Finding", "CODES", "Code", "exit_status"]


def _codes(spec_: str | set[str] | list[str] | None) -> set[str] | None:
    if spec_ is None:
        return None
    items = spec_.split(",") if isinstance(spec_, str) else list(spec_)
    return {c.strip().upper() for c in items if c.strip()}


def _error_finding(code: str, exc: Mpeg4faError, source: str) -> Finding:
    line = getattr(exc, "lineno", None)
    col = getattr(exc, "colno", None)
    src = getattr(exc, "source", None) or source
    msg = getattr(exc, "msg", None) or exc.message
    return Finding(code, CODES[code].severity, msg, src, line, col)


def validate(scene: Any, *, stream: Any = None, select: Any = None, ignore: Any = None, motion: bool = True,
             face: str | None = None, strict_bifs: bool = False,
             stream_options: dict | None = None) -> list[Finding]:
    """Validate a face model.

    scene: a path (``.wrl``, ``.wrl.gz``, ``.bt``) or a parsed :class:`~mpeg4fa.scene.nodes.Scene`.
    stream: optional path or :class:`~mpeg4fa.fap.FapStream` to check against the model (STR*).
    select / ignore: code prefixes (``"FDP,MOT003"``) to keep / drop.  motion: run the MOT* decode checks.
    strict_bifs: D17 aliases are errors (SYN001), node-type findings BIF001 are errors, and a BT scene must
    have one Group/OrderedGroup at the top (BIF002) — the D18 form GPAC's MP4Box accepts.
    stream_options: keywords of the stream reader (``mpeg4fa.options`` stage "stream": lenient, v20_divisor, ...).
    """
    from ..scene.nodes import Scene

    src = str(scene) if not isinstance(scene, Scene) else scene.source
    col = Collector(src, _codes(select), _codes(ignore))
    if not isinstance(scene, Scene):
        loaded = _load(Path(scene), src, strict_bifs, col)
        if loaded is None:
            return _sorted(col.findings)
        scene = loaded
    else:
        _bifs_findings(scene, strict_bifs, col)
    if scene.protos:
        from ..scene import expand_protos

        try:
            scene = expand_protos(scene)
        except ParseError as exc:
            col.findings.append(_error_finding("SYN001", exc, src))
            return _sorted(col.findings)
    from . import scene_checks as S

    face_node = S.find_face(scene, face)
    fdp = face_node.get("fdp") if face_node is not None else None
    if face_node is None or fdp is None:
        col.add("SYN002", "the scene has no Face node" if face_node is None else "the Face node has no FDP",
                face_node.pos if face_node is not None else None)
        return _sorted(col.findings)
    graph_ids, ifs_nodes = S.graph_nodes(fdp)
    S.check_feature_points(fdp, col)
    by_key = S.check_tables(fdp, graph_ids, col)
    S.check_coverage(by_key, fdp, col)
    S.check_meshes(ifs_nodes, col)
    model = None
    if not any(f.severity == "error" for f in col.findings):
        from ..model import FaceModel

        try:
            model = FaceModel.from_scene(scene, face=face)
        except Mpeg4faError as exc:
            col.findings.append(_error_finding("TAB007" if "faceSceneGraphNode" in str(exc) else "SYN001", exc,
                                               scene.source))
    if model is not None:
        from .motion import check_motion, check_surface

        check_surface(model, col)
        if motion and _any_motion(col):
            check_motion(model, col)
    if stream is not None:
        from .stream_checks import check_stream

        check_stream(model, stream, col, stream_options)
    return _sorted(col.findings)


def _load(path: Path, src: str, strict_bifs: bool, col: Collector) -> Any:
    """Read the scene; under ``strict_bifs`` every node-type violation is reported (BIF001 errors), not only
    the first one the strict reader stops at."""
    from ..scene import load

    try:
        scene = load(path, strict_bifs=strict_bifs)
    except ParseError as exc:
        if not strict_bifs:
            col.findings.append(_error_finding("SYN001", exc, src))
            return None
        try:
            lenient = load(path)
        except ParseError:
            col.findings.append(_error_finding("SYN001", exc, src))
            return None
        ndt = [d for d in lenient.diagnostics if d.code == "BIF001"]
        if not any((d.line, d.col) == (getattr(exc, "lineno", None), getattr(exc, "colno", None)) for d in ndt):
            col.findings.append(_error_finding("SYN001", exc, src))
        _bifs_findings(lenient, True, col)
        return None
    _bifs_findings(scene, strict_bifs, col)
    return scene


def _bifs_findings(scene: Any, strict_bifs: bool, col: Collector) -> None:
    """BIF001 from the reader's node-type diagnostics (D18 rule 1); BIF002 for a BT top level that is not one
    SFTopNode (D18 rule 3, only under ``strict_bifs``)."""
    from ..scene import ndt

    for d in scene.diagnostics:
        if d.code == ndt.CODE:  # a Diagnostic has source, line and col, as a SourcePos
            col.add(ndt.CODE, d.message, d, severity="error" if strict_bifs else None)
    if strict_bifs and scene.format == "bt":
        roots = scene.roots
        if len(roots) != 1 or "SFTopNode" not in ndt.ndts_of(roots[0].type):
            what = f"{len(roots)} top-level nodes" if len(roots) != 1 else f"a {roots[0].type} at the top"
            pos = roots[1].pos if len(roots) > 1 else (roots[0].pos if roots else None)
            col.add("BIF002", f"the BT scene has {what}; GPAC needs one Group or OrderedGroup holding the scene "
                    "(D18; mpeg4fa scene convert --bifs writes it)", pos)


def _any_motion(col: Collector) -> bool:
    return any(c.startswith("MOT") and col.wants(c) for c in CODES)


def _sorted(findings: list[Finding]) -> list[Finding]:
    return sorted(findings, key=lambda f: (f.source, f.line or 0, f.col or 0, f.code))


def exit_status(findings: list[Finding], strict: bool = False) -> int:
    """0 clean, 1 warnings under ``strict``, 2 errors (the CLI's exit codes)."""
    if any(f.severity == "error" for f in findings):
        return 2
    if strict and any(f.severity == "warning" for f in findings):
        return 1
    return 0
