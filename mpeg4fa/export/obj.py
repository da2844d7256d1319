"""Wavefront OBJ sequence: ``out/frame_00000.obj`` … (named by stream frame number) plus ``materials.mtl``.

Each file holds one object (``o``) per mesh instance, in the Face frame with all Transforms applied (D9),
with ``usemtl`` naming that instance's material (its Shape's diffuse colour, ``AnimatedMesh.color``).
Texture coordinates (``vt``) and vertex colours (``v x y z r g b``) are written when the mesh has them.
The folder is written atomically (a temporary folder moved in only when every file was written).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_dir
from ._common import Progress, check_animation, frame_file_names, iterate, mesh_color, unique_names

MTL_NAME = "materials.mtl"


def _fmt_rows(prefix: str, a: np.ndarray, fmt: str, per: int = 1) -> str:
    """Rows of ``a`` as ``prefix v0 v1 …`` lines, ``fmt`` taking ``per`` columns (one %-format for all)."""
    if not len(a):
        return ""
    line = prefix + " " + " ".join([fmt] * (a.shape[1] // per)) + "\n"
    return (line * len(a)) % tuple(a.ravel().tolist())


def write_mtl(anim: Any, path: Path, names: list[str]) -> None:
    """One ``newmtl`` per mesh instance with its diffuse colour."""
    lines = ["# mpeg4fa materials: one per mesh instance (Shape Material diffuseColor)\n"]
    for name, mesh in zip(names, anim.meshes):
        r, g, b = mesh_color(mesh)
        lines.append(f"newmtl {name}\nKa 0 0 0\nKd {r:.6g} {g:.6g} {b:.6g}\nKs 0 0 0\nd 1\nillum 1\n\n")
    path.write_text("".join(lines), encoding="utf-8")


def write(animation: Any, path: Path, *, progress: Progress | None = None, **_: Any) -> list[Path]:
    """Write ``animation`` as a folder ``path`` of per-frame OBJ files and a ``.mtl``; returns the files."""
    check_animation(animation)
    path = Path(path)
    names = unique_names([m.name for m in animation.meshes])
    files = frame_file_names(animation.frame_numbers, ".obj")
    # Static parts of every frame: faces (with the running vertex offset), texcoords, material lines.
    static_faces: list[str] = []
    static_vt: list[str] = []
    offset = 0
    vt_offset = 0
    for name, mesh in zip(names, animation.meshes):
        n = mesh.points.shape[1]
        f = np.asarray(mesh.faces, np.int64) + 1 + offset
        if mesh.texcoords is not None:
            uv = np.asarray(mesh.texcoords, np.float64)
            static_vt.append(_fmt_rows("vt", uv, "%.7g"))
            ft = np.asarray(mesh.faces, np.int64) + 1 + vt_offset
            face_txt = _fmt_rows("f", np.stack([f, ft], -1).reshape(-1, 6), "%d/%d", 2)
            vt_offset += len(uv)
        else:
            static_vt.append("")
            face_txt = _fmt_rows("f", f, "%d")
        static_faces.append(f"usemtl {name}\ns off\n{face_txt}")
        offset += n
    with atomic_dir(path) as tmp:
        write_mtl(animation, tmp / MTL_NAME, names)
        for t in iterate(range(animation.n_frames), animation.n_frames, "OBJ frames", progress):
            parts = [f"# mpeg4fa frame {int(animation.frame_numbers[t])} t={float(animation.times[t]):.6f}s\n"
                     f"mtllib {MTL_NAME}\n"]
            for k, (name, mesh) in enumerate(zip(names, animation.meshes)):
                v = np.asarray(mesh.points[t], np.float64)
                if mesh.vertex_colors is not None:
                    v = np.hstack([v, np.asarray(mesh.vertex_colors, np.float64)])
                parts.append(f"o {name}\n{_fmt_rows('v', v, '%.8g')}{static_vt[k]}{static_faces[k]}")
            (tmp / files[t]).write_text("".join(parts), encoding="utf-8")
    return [path / MTL_NAME] + [path / f for f in files]
