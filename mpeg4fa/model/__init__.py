"""Face models: ``FaceModel.from_scene(scene)`` and ``load_model(path)`` (D1, D2, D4, D5, D8, D9, D12).

``load_model(None)`` loads the embedded default model (``mpeg4fa._models/default_face.wrl[.gz]``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ..errors import ValidationError
from .facemodel import CoordInfo, FaceModel, MeshInstance, TransformInfo
from .fapu import explicit_fapu, parse_fapu_option
from .tables import CoordTargets, TableInfo, TransformOp

__all__ = ["FaceModel", "MeshInstance", "CoordInfo", "TransformInfo", "CoordTargets", "TableInfo",
           "TransformOp", "load_model", "default_model_path", "explicit_fapu", "parse_fapu_option"]


def default_model_path() -> Path:
    """Path of the embedded default face model; ValidationError if this build has none."""
    from .._data import data_dir

    for name in ("default_face.wrl.gz", "default_face.wrl"):
        p = data_dir("models").joinpath(name)
        if p.is_file():
            return Path(str(p))
    raise ValidationError("this build has no embedded default face model (mpeg4fa/_models/default_face.wrl"
                          "[.gz]; `make model` generates it); pass a scene with --model")


def load_model(path: str | Path | None = None, *, face: str | None = None,
               fapu: Mapping[str, float] | None = None, displacement_order: str = "vertex",
               fit: str = "ignore", scene_format: str = "auto", strict_bifs: bool = False,
               limits=None, **unknown) -> FaceModel:
    """Load a scene file (VRML97 / BT, D9) and build its :class:`FaceModel`; ``None`` = the default model.
    ``limits``: :class:`mpeg4fa.limits.Limits` for the scene reader and the model (default: the process's).
    The options are those of :data:`mpeg4fa.options.OPTIONS` (stages "scene" and "model")."""
    from .. import options as _options, scene as _scene

    if unknown:
        _options.check_keywords("load_model", unknown, _options.names("scene", "model") + ("limits",))
    _options.checked({"scene_format": scene_format, "strict_bifs": strict_bifs, "face": face, "fit": fit,
                      "displacement_order": displacement_order})

    p = default_model_path() if path is None else Path(path)
    sc = _scene.load(p, format=scene_format, strict_bifs=strict_bifs, limits=limits)
    return FaceModel.from_scene(sc, face=face, fapu=fapu, displacement_order=displacement_order, fit=fit,
                                limits=limits)
