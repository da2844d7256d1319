"""Binary PLY sequence: ``out/frame_00000.ply`` … (named by stream frame number).

Each file holds every mesh instance (Face frame, all Transforms applied, D9) as one vertex/face list:
vertices ``x y z`` (float32) and ``red green blue`` (uchar, from the vertex colours or the Shape's diffuse
colour), faces ``vertex_indices`` (uchar count + int32) and ``object`` (int32: the mesh instance number;
``comment object K NAME FIRST_VERTEX COUNT`` header lines name them).  Little-endian; written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_dir
from ._common import Progress, check_animation, frame_file_names, iterate, mesh_color, unique_names

VERTEX_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
FACE_DTYPE = np.dtype([("n", "u1"), ("v", "<i4", (3,)), ("object", "<i4")])


def write(animation: Any, path: Path, *, progress: Progress | None = None, **_: Any) -> list[Path]:
    """Write ``animation`` as a folder ``path`` of per-frame binary PLY files; returns the files."""
    check_animation(animation)
    path = Path(path)
    names = unique_names([m.name for m in animation.meshes])
    files = frame_file_names(animation.frame_numbers, ".ply")
    n_total = sum(m.points.shape[1] for m in animation.meshes)
    verts = np.zeros(n_total, VERTEX_DTYPE)
    face_parts = []
    comments = []
    offset = 0
    for k, (name, mesh) in enumerate(zip(names, animation.meshes)):
        n = mesh.points.shape[1]
        if mesh.vertex_colors is not None:
            rgb = np.asarray(mesh.vertex_colors, np.float64)
        else:
            rgb = np.broadcast_to(np.asarray(mesh_color(mesh)), (n, 3))
        rgb8 = np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)
        for i, ch in enumerate(("red", "green", "blue")):
            verts[ch][offset:offset + n] = rgb8[:, i]
        f = np.zeros(len(mesh.faces), FACE_DTYPE)
        f["n"] = 3
        f["v"] = np.asarray(mesh.faces, np.int64) + offset
        f["object"] = k
        face_parts.append(f)
        comments.append(f"comment object {k} {name} {offset} {n}\n")
        offset += n
    faces = np.concatenate(face_parts) if face_parts else np.zeros(0, FACE_DTYPE)
    face_bytes = faces.tobytes()
    with atomic_dir(path) as tmp:
        for t in iterate(range(animation.n_frames), animation.n_frames, "PLY frames", progress):
            header = ("ply\nformat binary_little_endian 1.0\n"
                      f"comment mpeg4fa frame {int(animation.frame_numbers[t])} t={float(animation.times[t]):.6f}s\n"
                      + "".join(comments) +
                      f"element vertex {n_total}\nproperty float x\nproperty float y\nproperty float z\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                      f"element face {len(faces)}\nproperty list uchar int vertex_indices\nproperty int object\n"
                      "end_header\n")
            xyz = np.concatenate([np.asarray(m.points[t], np.float32) for m in animation.meshes])
            verts["x"], verts["y"], verts["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
            with open(tmp / files[t], "wb") as fh:
                fh.write(header.encode("ascii"))
                fh.write(verts.tobytes())
                fh.write(face_bytes)
    return [path / f for f in files]
