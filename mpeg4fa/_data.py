"""Where the package's data folders are: ``models/`` (the default face), ``facedefs/`` (recipes, phoneme
sets) and ``conformance/`` (the suite).  A wheel ships them as the packages ``mpeg4fa._models``,
``mpeg4fa._facedefs`` and ``mpeg4fa.conformance.cases`` (setup.py: the last is ``conformance/cases/``, the
case folders alone, without their generator, as the data of the runner package ``mpeg4fa.conformance``); a source checkout has them as top-level folders beside ``mpeg4fa/``."""

from __future__ import annotations

from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

FOLDERS = ("models", "facedefs", "conformance")
#: the package each data folder is installed as
PACKAGES = {"models": "mpeg4fa._models", "facedefs": "mpeg4fa._facedefs", "conformance": "mpeg4fa.conformance.cases"}


def data_dir(name: str) -> Traversable:
    """The data folder ``name`` (one of :data:`FOLDERS`) as an importlib.resources Traversable
    (``conformance``: the folder of case folders)."""
    if name not in FOLDERS:
        raise ValueError(f"unknown data folder {name!r}")
    try:
        return resources.files(PACKAGES[name])
    except ModuleNotFoundError:
        base = Path(__file__).resolve().parent.parent / name
        return base / "cases" if name == "conformance" else base


def data_path(name: str) -> Path:
    """The data folder ``name`` as a file-system path (the installed package folder, or the checkout's)."""
    found = data_dir(name)
    if isinstance(found, Path):
        return found
    paths = getattr(found, "_paths", None)  # a namespace package (no __init__.py): importlib's MultiplexedPath
    return Path(paths[0]) if paths else Path(str(found))


def built_libraries(module_file: str, stem: str) -> list[Path]:
    """The compiled ctypes libraries ``stem*.so`` (or .pyd/.dylib) for the module at ``module_file``: next to it
    (the installed package), else in an installed copy of mpeg4fa on sys.path (a source checkout run beside
    its installed wheel)."""
    import sys

    here = Path(module_file).resolve().parent
    sub = here.relative_to(Path(__file__).resolve().parent)          # e.g. animate, fba
    dirs = [here] + [Path(p) / "mpeg4fa" / sub for p in sys.path if p and "site-packages" in p]
    out: list[Path] = []
    for d in dirs:
        for ext in (".so", ".pyd", ".dylib"):
            out += sorted(d.glob(f"{stem}*{ext}"))
    return out
