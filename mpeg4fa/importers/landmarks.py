"""Any mesh + a feature-point map → MPEG-4 face model through :mod:`mpeg4fa.authoring`.

A map file (JSON or TOML) gives, per MPEG-4 feature point label, either a vertex index (``"2.1": 152``) or a
position (``"3.5": [x, y, z]``); points it leaves out are estimated by the map's rules or, failing those,
from their left/right mirror or their group (and projected onto the surface).  The built-in ``mediapipe``
map covers the MediaPipe canonical face mesh (468 landmarks, +x = the face's left, +y up, +z forward, the
same axes as MPEG-4, MPEG4-FBA.md §4.2).
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .. import spec
from ..errors import ParseError, ValidationError
from ._points import Estimate, resolve_points

#: MPEG-4 feature point -> MediaPipe face-mesh landmark index (the points the mesh supplies)
MEDIAPIPE_VERTEX: dict[str, int] = {
    "2.1": 152, "2.2": 13, "2.3": 14, "2.4": 308, "2.5": 78, "2.10": 199, "2.13": 397, "2.14": 172,
    "3.1": 386, "3.2": 159, "3.3": 374, "3.4": 145, "3.7": 263, "3.8": 133, "3.11": 362, "3.12": 33,
    "4.1": 336, "4.2": 107, "4.3": 334, "4.4": 105, "4.5": 300, "4.6": 70,
    "5.1": 280, "5.2": 50,
    "8.1": 0, "8.2": 17, "8.3": 291, "8.4": 61,
    "9.1": 327, "9.2": 98, "9.3": 1, "9.15": 2,
    "11.1": 10,
}
_M = "mean_points"
#: estimates for the points the canonical mesh does not have (offsets in mesh heights)
MEDIAPIPE_ESTIMATE: dict[str, Estimate] = {
    "2.6": (_M, ("2.2", "2.4"), (0, 0, 0)), "2.7": (_M, ("2.2", "2.5"), (0, 0, 0)),
    "2.8": (_M, ("2.3", "2.4"), (0, 0, 0)), "2.9": (_M, ("2.3", "2.5"), (0, 0, 0)),
    "2.11": (_M, ("2.1", "2.13"), (0, 0.02, 0.02)), "2.12": (_M, ("2.1", "2.14"), (0, 0.02, 0.02)),
    "3.5": (_M, ("3.7", "3.11"), (0, 0, 0)), "3.6": (_M, ("3.8", "3.12"), (0, 0, 0)),
    "3.9": (_M, ("3.3",), (0, -0.02, 0)), "3.10": (_M, ("3.4",), (0, -0.02, 0)),
    "3.13": (_M, ("3.1",), (0, 0.02, 0)), "3.14": (_M, ("3.2",), (0, 0.02, 0)),
    "5.3": (_M, ("5.1", "3.7"), (0, 0, 0)), "5.4": (_M, ("5.2", "3.12"), (0, 0, 0)),
    "6.1": (_M, ("2.2", "2.3"), (0, 0, -0.02)), "6.2": (_M, ("2.2", "2.3"), (0, 0, -0.05)),
    "6.3": (_M, ("2.2", "2.4"), (0, 0, -0.03)), "6.4": (_M, ("2.2", "2.5"), (0, 0, -0.03)),
    "7.1": (_M, ("2.13", "2.14"), (0, 0.1, -0.25)),
    "8.5": (_M, ("8.1", "8.3"), (0, 0, 0)), "8.6": (_M, ("8.1", "8.4"), (0, 0, 0)),
    "8.7": (_M, ("8.2", "8.3"), (0, 0, 0)), "8.8": (_M, ("8.2", "8.4"), (0, 0, 0)),
    "8.9": (_M, ("8.1", "8.6"), (0, 0.005, 0)), "8.10": (_M, ("8.1", "8.5"), (0, 0.005, 0)),
    "9.4": (_M, ("9.15", "9.2"), (0, 0, 0)), "9.5": (_M, ("9.15", "9.1"), (0, 0, 0)),
    "9.6": (_M, ("3.8", "3.11"), (-0.02, 0, 0.05)), "9.7": (_M, ("3.8", "3.11"), (0.02, 0, 0.05)),
    "9.12": (_M, ("9.3", "3.8", "3.11"), (0, 0, 0.05)),
    "9.13": (_M, ("9.12", "9.1"), (0, 0.02, 0)), "9.14": (_M, ("9.12", "9.2"), (0, 0.02, 0)),
    "9.8": (_M, ("2.2",), (0, 0, -0.01)), "9.9": (_M, ("2.3",), (0, -0.02, -0.01)),
    "9.10": (_M, ("2.2",), (0, 0, -0.01)), "9.11": (_M, ("2.3",), (0, 0, -0.01)),
    "10.1": (_M, ("3.7",), (0.12, 0.0, -0.3)), "10.2": (_M, ("3.12",), (-0.12, 0.0, -0.3)),
    "10.3": (_M, ("10.1", "10.5"), (0, 0, -0.03)), "10.4": (_M, ("10.2", "10.6"), (0, 0, -0.03)),
    "10.5": (_M, ("10.1",), (0, -0.2, 0)), "10.6": (_M, ("10.2",), (0, -0.2, 0)),
    "10.7": (_M, ("10.5",), (-0.01, 0.02, 0.02)), "10.8": (_M, ("10.6",), (0.01, 0.02, 0.02)),
    "10.9": (_M, ("10.1",), (-0.01, -0.03, 0.02)), "10.10": (_M, ("10.2",), (0.01, -0.03, 0.02)),
    "11.2": (_M, ("11.1", "4.6"), (-0.05, 0.05, 0)), "11.3": (_M, ("11.1", "4.5"), (0.05, 0.05, 0)),
    "11.4": (_M, ("11.1",), (0, 0.05, -0.2)), "11.5": (_M, ("11.4",), (0, 0.02, 0)),
    "11.6": (_M, ("11.4",), (0, -0.2, -0.3)),
}
MAPS = {"mediapipe": (MEDIAPIPE_VERTEX, MEDIAPIPE_ESTIMATE)}
OFF_SURFACE = ("7.1", "11.5")


def read_map(path: str | Path) -> tuple[dict[str, int], dict[str, np.ndarray]]:
    """A feature-point map file: {label: vertex index | [x, y, z]} as JSON (``.json``) or TOML (``.toml``,
    keys quoted: ``"2.1" = 152``).  Returns (vertex map, position map)."""
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except json.JSONDecodeError as exc:
        raise ParseError(f"not valid JSON: {exc.msg}", source=str(p), line=exc.lineno, col=exc.colno) from None
    except tomllib.TOMLDecodeError as exc:
        raise ParseError(f"not valid TOML: {exc}", source=str(p)) from None
    if isinstance(data, dict) and "points" in data and isinstance(data["points"], dict):
        data = data["points"]
    if not isinstance(data, dict):
        raise ParseError("a feature-point map is an object {label: vertex or [x, y, z]}", source=str(p), line=1, col=1)
    verts, pos = {}, {}
    for label, v in data.items():
        spec.feature_point(label)
        if isinstance(v, int) and not isinstance(v, bool):
            verts[label] = v
        elif isinstance(v, list) and len(v) == 3 and all(isinstance(c, (int, float)) for c in v) \
                and np.all(np.isfinite(v)):
            pos[label] = np.asarray(v, float)
        else:
            raise ParseError(f"feature point {label}: expected a vertex index or [x, y, z], got {v!r}", source=str(p))
    return verts, pos


def landmark_points(V: np.ndarray, F: np.ndarray, landmarks: str | Path = "mediapipe") -> tuple[np.ndarray, list[str]]:
    """(84, 3) feature points for mesh (V, F) from a built-in map name or a map file; and the estimated labels."""
    if isinstance(landmarks, str) and landmarks in MAPS:
        direct, estimates = MAPS[landmarks]
        direct = dict(direct)
        positions: dict[str, np.ndarray] = {}
    else:
        direct, positions = read_map(landmarks)
        estimates = {}
    bad = [(k, v) for k, v in direct.items() if not 0 <= v < len(V)]
    if bad:
        raise ValidationError(f"feature point {bad[0][0]}: vertex {bad[0][1]} is outside 0..{len(V) - 1}")
    rules = dict(estimates)
    for q in spec.feature_points():
        if q.label in direct or q.label in positions or q.label in rules:
            continue
        if q.mirror and (q.mirror in direct or q.mirror in positions):
            rules[q.label] = ("mirror", (q.mirror,), (0, 0, 0))
        else:
            rules[q.label] = ("group", (q.group,), (0, 0, 0))
    pts = resolve_points(V, F, direct, rules, OFF_SURFACE, positions)
    return pts, sorted(rules, key=spec.fdp_index)


def load_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(V (N, 3) float64, F (M, 3) int64) of an OBJ/PLY/glTF mesh, vertex order kept (trimesh process=False)."""
    import trimesh

    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"{p}: no such mesh file")
    try:
        mesh: Any = trimesh.load(str(p), process=False, maintain_order=True, force="mesh")
    except Exception as exc:  # trimesh raises many types on bad files
        raise ParseError(f"cannot read the mesh: {exc}", source=str(p)) from None
    V = np.asarray(mesh.vertices, float)
    F = np.asarray(mesh.faces, np.int64)
    if not len(V) or not len(F) or not np.isfinite(V).all():
        raise ValidationError(f"{p}: the mesh is empty or has non-finite vertices")
    return V, F


def import_mesh(mesh_path: str | Path, landmarks: str | Path = "mediapipe", **author_options: Any):
    """Mesh file + feature-point map → (Scene from :func:`mpeg4fa.authoring.author`, estimated labels)."""
    from ..authoring import author

    V, F = load_mesh(mesh_path)
    pts, estimated = landmark_points(V, F, landmarks)
    scene = author(V, F, pts, **author_options)
    return scene, estimated
