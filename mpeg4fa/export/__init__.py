"""Exporters: one registry table (format name -> writer module, suffixes).

Every writer module exposes ``write(animation, path, **options) -> list[pathlib.Path]`` (the files
written) and writes atomically (``mpeg4fa._io``).  ``write()`` below picks the format from ``format`` or
the output suffix.  The writers are imported lazily (pxr and pygltflib are heavy).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import UnsupportedError


@dataclass(frozen=True)
class ExportFormat:
    name: str
    module: str
    suffixes: tuple[str, ...]
    description: str
    sequence: bool = False  # writes a folder of per-frame files

    def writer(self):
        return importlib.import_module(self.module).write


#: The registry. Order = order in ``mpeg4fa formats``.
FORMATS: dict[str, ExportFormat] = {}


def register_exporter(fmt: ExportFormat) -> None:
    """Add (or replace) a format in the registry."""
    FORMATS[fmt.name] = fmt


for _fmt in (
    ExportFormat("npz", "mpeg4fa.export.npz", (".npz",), "NumPy archive of per-frame points (the decoder's layout)"),
    ExportFormat("obj", "mpeg4fa.export.obj", (), "Wavefront OBJ sequence (folder of frame_NNNNN.obj + .mtl)", True),
    ExportFormat("ply", "mpeg4fa.export.ply", (), "binary PLY sequence (folder of frame_NNNNN.ply)", True),
    ExportFormat("glb", "mpeg4fa.export.gltf", (".glb",), "glTF 2.0 binary with morph-target animation"),
    ExportFormat("gltf", "mpeg4fa.export.gltf", (".gltf",), "glTF 2.0 JSON + embedded buffer with morph-target animation"),
    ExportFormat("usdc", "mpeg4fa.export.usd", (".usdc", ".usd"), "USD crate with time-sampled points"),
    ExportFormat("usda", "mpeg4fa.export.usd", (".usda",), "USD text with time-sampled points"),
):
    register_exporter(_fmt)


def format_for(path: str | Path, format: str | None = None) -> ExportFormat:
    """The registry entry for an explicit ``format`` name or, failing that, ``path``'s suffix."""
    if format:
        try:
            return FORMATS[format.lower()]
        except KeyError:
            raise UnsupportedError(f"unknown export format {format!r} (known: {', '.join(FORMATS)})") from None
    suffix = Path(path).suffix.lower()
    for fmt in FORMATS.values():
        if suffix in fmt.suffixes:
            return fmt
    raise UnsupportedError(
        f"{path}: cannot tell the export format from the suffix {suffix or '(none)'!r}; use --format "
        f"({', '.join(FORMATS)})")


def write(animation: Any, path: str | Path, format: str | None = None, **options: Any) -> list[Path]:
    """Write ``animation`` to ``path`` in ``format`` (or by suffix); returns the files written."""
    fmt = format_for(path, format)
    return fmt.writer()(animation, Path(path), format=fmt.name, **options)
