"""``author()`` for a plain mesh, and the feature-point file reader.

Feature-point files (JSON or TOML; docs/model.md): ``{"points": {"2.1": [x, y, z], "3.5": 1234, ...}}``
where a value is a position (model units) or a vertex id of the mesh; or ``{"points": [...84 entries...]}``
in D12 order (fdp_index 0..83).  All 84 points are needed.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .. import spec
from ..errors import ValidationError
from ..scene.nodes import Scene
from .recipes import load_fap_recipes, load_highlevel
from .rig import Part, Rig
from .tables import TableBuilder


def read_points(path: Any) -> dict[str, Any]:
    """label -> (3,) float64 position or int vertex id; ValidationError with the file name on bad input."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValidationError(f"cannot read feature points: {exc.strerror}", source=str(p)) from None
    except UnicodeDecodeError:
        raise ValidationError("feature-point file is not UTF-8 text", source=str(p)) from None
    if p.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ValidationError(f"invalid TOML: {exc}", source=str(p)) from None
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValidationError(f"invalid JSON: {exc.msg}", source=str(p), line=exc.lineno,
                                  col=exc.colno) from None
    return normalise_points(data.get("points") if isinstance(data, dict) else data, str(p))


def normalise_points(raw: Any, source: str = "<points>") -> dict[str, Any]:
    labels = spec.FEATURE_POINT_LABELS
    if isinstance(raw, np.ndarray):
        raw = raw.tolist()
    if isinstance(raw, (list, tuple)):
        if len(raw) != len(labels):
            raise ValidationError(f"expected {len(labels)} feature points in D12 order, got {len(raw)}",
                                  source=source)
        raw = dict(zip(labels, raw))
    if not isinstance(raw, dict):
        raise ValidationError("expected 'points': a table label -> [x, y, z] or vertex id", source=source)
    out: dict[str, Any] = {}
    for key, v in raw.items():
        lab = str(key)
        if lab not in labels:
            raise ValidationError(f"unknown feature point {lab!r} (labels are 2.1 .. 11.6)", source=source)
        if isinstance(v, bool):
            raise ValidationError(f"feature point {lab}: expected [x, y, z] or a vertex id", source=source)
        if isinstance(v, np.ndarray) and v.shape == (3,):
            v = v.tolist()
        if isinstance(v, (int, np.integer)):
            if v < 0:
                raise ValidationError(f"feature point {lab}: vertex id {v} is negative", source=source)
            out[lab] = int(v)
            continue
        a = np.asarray(v, dtype=object)
        if a.shape != (3,) or not all(isinstance(c, (int, float, np.floating, np.integer)) and not isinstance(c, bool)
                                      for c in a):
            raise ValidationError(f"feature point {lab}: expected [x, y, z] or a vertex id, got {v!r}",
                                  source=source)
        a = a.astype(np.float64)
        if not np.isfinite(a).all():
            raise ValidationError(f"feature point {lab}: coordinates must be finite (D10)", source=source)
        out[lab] = a
    missing = [lab for lab in labels if lab not in out]
    if missing:
        shown = ", ".join(missing[:8]) + (" ..." if len(missing) > 8 else "")
        raise ValidationError(f"{len(missing)} of the 84 feature points are missing: {shown}", source=source)
    return out


def author_arrays(vertices: Any, faces: Any, points: Any, *, recipes: Any = None, highlevel: Any = None,
                  colors: Any = None, name: str = "Face", source: str = "<authored>") -> Scene:
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) < 3:
        raise ValidationError(f"vertices must be (n, 3) with n >= 3, got shape {V.shape}", source=source)
    if not np.isfinite(V).all():
        raise ValidationError("vertices must be finite (D10)", source=source)
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0 or not np.issubdtype(F.dtype, np.integer):
        raise ValidationError(f"faces must be (m, 3) integer vertex ids, got shape {F.shape}", source=source)
    F = F.astype(np.int64)
    if F.min() < 0 or F.max() >= len(V):
        raise ValidationError(f"faces reference vertex {int(F.max()) if F.max() >= len(V) else int(F.min())}"
                              f", outside 0..{len(V) - 1}", source=source)
    pts = normalise_points(points, source)
    P = np.zeros((84, 3))
    fp_vertex: dict[str, tuple[str, int]] = {}
    for fp in spec.feature_points():
        v = pts[fp.label]
        if isinstance(v, int):
            if v >= len(V):
                raise ValidationError(f"feature point {fp.label}: vertex id {v} is outside 0..{len(V) - 1}",
                                      source=source)
            P[fp.fdp_index] = V[v]
            fp_vertex[fp.label] = ("Skin", v)
        else:
            P[fp.fdp_index] = v
    C = None
    if colors is not None:
        C = np.asarray(colors, np.float64)
        if C.shape != V.shape or not np.isfinite(C).all():
            raise ValidationError(f"colors must be finite (n, 3) like the vertices, got {C.shape}", source=source)
        C = np.clip(C, 0, 1)
    rig = Rig([Part("Skin", V, F, C, diffuse=(0.86, 0.68, 0.56), group="head", role="skin")], P, fp_vertex)
    rig.fapu()      # D1 check with a clear message before any work
    tb = TableBuilder(rig, load_fap_recipes(recipes))
    vis, exp = load_highlevel(highlevel)
    return tb.scene(vis, exp, name=name, source=source)


def author_file(path: Any, points_file: Any, **kw: Any) -> Scene:
    """Load OBJ/PLY/glTF/... with trimesh (``process=False``, vertex order kept), or a scene file (its largest
    IndexedFaceSet), and author it."""
    p = Path(path)
    if not p.is_file():
        raise ValidationError("mesh file not found", source=str(p))
    suffix = "".join(p.suffixes[-2:]).lower()
    if p.suffix.lower() in (".wrl", ".bt") or suffix == ".wrl.gz":
        from .. import scene as _scene
        from .simplify import _triangles

        sc = _scene.load(p)
        ifs = [n for n in sc.find("IndexedFaceSet") if n.get("coord") is not None]
        if not ifs:
            raise ValidationError("the scene has no IndexedFaceSet", source=str(p))
        big = max(ifs, key=lambda n: len(n.get("coord").get("point")))
        V = np.asarray(big.get("coord").get("point"), np.float64)
        F = _triangles(big, len(V))
    else:
        import trimesh

        try:
            mesh: Any = trimesh.load(str(p), process=False, maintain_order=True, force="mesh")
        except Exception as exc:  # trimesh raises many kinds
            raise ValidationError(f"cannot read mesh: {exc}", source=str(p)) from None
        V = np.asarray(mesh.vertices, np.float64)
        F = np.asarray(mesh.faces, np.int64)
    kw.setdefault("source", p.name)
    return author_arrays(V, F, read_points(points_file), **kw)
