"""Where the package's data folders are: ``models/`` (the default face), ``facedefs/`` (recipes, phoneme
sets) and ``conformance/`` (the suite).  A wheel ships them as the packages ``mpeg4fa._models``,
``mpeg4fa._facedefs`` and ``mpeg4fa._conformance`` (setup.py); a source checkout, whose ``mpeg4fa/`` shadows
the installed copy, has them as top-level folders beside ``mpeg4fa/``."""

from __future__ import annotations

from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

FOLDERS = ("models", "facedefs", "conformance")


def data_dir(name: str) -> Traversable:
    """The data folder ``name`` (one of :data:`FOLDERS`) as an importlib.resources Traversable."""
    if name not in FOLDERS:
        raise ValueError(f"unknown data folder {name!r}")
    try:
        return resources.files(f"mpeg4fa._{name}")
    except ModuleNotFoundError:
        return Path(__file__).resolve().parent.parent / name
