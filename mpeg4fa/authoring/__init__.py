"""Authoring: FaceDefTables for a mesh with MPEG-4 feature points, decimation with table remap, and the
embedded default face model (``mpeg4fa.authoring.default_model``).

Python API::

    from mpeg4fa.authoring import author, author_mesh_file, load_points, simplify_scene
    scene = author(vertices, faces, points)                 # -> mpeg4fa.scene.Scene
    scene = author_mesh_file("head.obj", "head_fp.json")
    small = simplify_scene(scene, 3000, uv=True)

Recipes (``facedefs/faps.toml``, ``facedefs/highlevel.toml``) and the feature-point file format are described
in ``docs/model.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from ..scene.nodes import Scene

__all__ = ["author", "author_mesh_file", "load_points", "simplify_scene", "build_default_model"]


def author(vertices: Any, faces: Any, points: Any, *, recipes: Any = None, highlevel: Any = None,
           colors: Any = None, name: str = "Face", source: str = "<authored>") -> "Scene":
    """A complete Face scene for one mesh: FDP (84 points), faceSceneGraph and FaceDefTables for all 66
    low-level FAPs, 14 visemes and 6 expressions.

    vertices: (n, 3) model units (+x = the face's left, +y up, +z forward); faces: (m, 3) vertex ids;
    points: (84, 3) positions in D12 order, or a mapping label -> position (3,) or vertex id (int), as
    :func:`load_points` returns; recipes / highlevel: paths of alternative ``faps.toml`` /
    ``highlevel.toml`` files (None = the packaged ones); colors: optional (n, 3) vertex colours in 0..1.
    """
    from .authoring_core import author_arrays

    return author_arrays(vertices, faces, points, recipes=recipes, highlevel=highlevel, colors=colors,
                         name=name, source=source)


def author_mesh_file(path: Any, points_file: Any, **kw: Any) -> "Scene":
    """:func:`author` for a mesh file (OBJ/PLY/glTF via trimesh, ``process=False``) and a points file."""
    from .authoring_core import author_file

    return author_file(path, points_file, **kw)


def load_points(path: Any) -> dict[str, Any]:
    """Read a feature-point file (JSON or TOML, docs/model.md): label -> (3,) position or int vertex id."""
    from .authoring_core import read_points

    return read_points(path)


def simplify_scene(scene: "Scene", target: int, uv: bool = False) -> "Scene":
    """Decimate the scene's largest face mesh to about ``target`` vertices, keeping the tables valid."""
    from .simplify import simplify_scene as _s

    return _s(scene, target, uv=uv)


def build_default_model() -> "Scene":
    """The embedded default model as a Scene (what ``make model`` writes)."""
    from .default_model import build

    return build()
