"""mpeg4fa: MPEG-4 facial animation, exact to the standard's FaceDefTables.

Pipeline (one sub-package per stage)::

    scene  (VRML97 / BIFS text  -> Scene of Nodes)
      -> model   (Scene -> FaceModel: meshes, feature points, FAPU, compiled FaceDefTables)
    fap    (.fap text           -> FapStream)
      -> animate (FaceModel × FapStream -> Animation)
        -> export (NPZ, OBJ/PLY sequences, glTF morph targets, USD) / render (PNG, MP4)
    speech (phoneme timings -> coarticulation -> FapStream);  authoring / validate / importers build and
    check models; conformance (the runner and its cases).  ``mpeg4fa.testing``: fixtures and fuzzers for
    tests and benchmarks (the library never imports it).

The library is quiet: it raises :class:`mpeg4fa.errors.Mpeg4faError` subclasses and reports warnings as
diagnostics; only the CLI prints.
"""

from __future__ import annotations

from ._version import __version__

from .errors import (  # noqa: E402
    Mpeg4faError, ParseError, ValidationError, LimitError, UnsupportedError, ExportError,
)

__all__ = [
    "__version__", "Mpeg4faError", "ParseError", "ValidationError", "LimitError", "UnsupportedError",
    "ExportError", "load_model", "decode", "read_fap", "load_scene",
]


def __getattr__(name: str):
    # Lazy top-level API, so importing mpeg4fa stays cheap.
    if name == "load_model":
        from .model import load_model
        return load_model
    if name == "decode":
        from .animate import decode
        return decode
    if name == "read_fap":
        from .fap import read_fap
        return read_fap
    if name == "load_scene":
        from .scene import load
        return load
    raise AttributeError(f"module 'mpeg4fa' has no attribute {name!r}")
