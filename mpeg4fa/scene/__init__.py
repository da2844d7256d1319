"""Face scenes: VRML97 (``#VRML V2.0 utf8``, ``.wrl``/``.wrl.gz``) and BIFS text (BT) → typed scene graph.

Pipeline::

    text ──parse()──▶ Scene (roots, defs, routes, protos; values typed per nodespec) ──write()──▶ text

Public API:

- :func:`parse` (text), :func:`load` (file; gzip by magic; UTF-8), :class:`Limits`;
- :func:`write` (``"vrml"`` or ``"bt"``), :func:`save` (format from the suffix; atomic; ``.gz`` with mtime 0),
  both in the BIFS-typed form of D18 by default (:func:`to_bifs`; :mod:`~mpeg4fa.scene.ndt` node data types);
- :func:`scenes_equal` (structural, with sharing), :func:`expand_protos` / :func:`proto_body`;
- :func:`summary` (what ``mpeg4fa info`` prints);
- :mod:`~mpeg4fa.scene.nodespec` (the node-spec table), :mod:`~mpeg4fa.scene.nodes` (data model).
"""

from __future__ import annotations

from .nodes import Node, Route, Scene, SFImage, SourcePos
from .parser import Limits
from .protos import IsRef, ProtoDecl, ScriptInterface
from .graph import expand_protos, proto_body, scenes_equal
from .reader import load, parse
from .summary import summary
from .writer import save, write
from .bifs import to_bifs

__all__ = [
    "Node", "Route", "Scene", "SFImage", "SourcePos", "Limits", "IsRef", "ProtoDecl", "ScriptInterface",
    "parse", "load", "write", "save", "to_bifs", "scenes_equal", "expand_protos", "proto_body", "summary",
]
