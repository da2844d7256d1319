"""``mpeg4fa author`` (FaceDefTables for a mesh + feature points) and ``mpeg4fa simplify`` (decimation with
table remap).  Thin wrappers over :mod:`mpeg4fa.authoring`."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import InputPath, echo_json, json_option, output_option, quiet_option


def _summary(scene, path: Path) -> dict:
    tables = scene.find("FaceDefTables")
    ifs = [n for n in scene.find("IndexedFaceSet") if n.get("coord") is not None]
    low = sorted({t.get("fapID") for t in tables if t.get("fapID") >= 3})
    vis = sorted({t.get("highLevelSelect") for t in tables if t.get("fapID") == 1})
    exp = sorted({t.get("highLevelSelect") for t in tables if t.get("fapID") == 2})
    return {"output": str(path), "meshes": {n.def_name or f"mesh{i}": len(n.get("coord").get("point"))
                                            for i, n in enumerate(ifs)},
            "low_level_faps": len(low), "visemes": len(vis), "expressions": len(exp)}


@click.command("author")
@click.argument("mesh", type=InputPath(path_type=Path))
@click.option("--points", "points", required=True, type=InputPath(path_type=Path),
              help="Feature points: JSON or TOML, label -> [x, y, z] or vertex id (docs/model.md).")
@output_option("Output scene: .wrl, .wrl.gz or .bt.", path_type=Path)
@click.option("--recipes", type=InputPath(path_type=Path), default=None,
              help="Alternative faps.toml (default: the packaged facedefs).")
@click.option("--highlevel", type=InputPath(path_type=Path), default=None,
              help="Alternative highlevel.toml (visemes and expressions).")
@click.option("--name", default="Face", show_default=True, help="DEF name of the Face node.")
@json_option
@quiet_option
def author(mesh: Path, points: Path, output: Path, recipes: Path | None, highlevel: Path | None, name: str,
           as_json: bool, quiet: bool) -> None:
    """Make FaceDefTables for MESH (OBJ/PLY/glTF or a scene) with its 84 feature points: all 66 low-level
    FAPs, 14 visemes and 6 expressions, written as a complete Face scene."""
    from ..authoring import author_mesh_file
    from ..scene import save

    scene = author_mesh_file(mesh, points, recipes=recipes, highlevel=highlevel, name=name)
    save(scene, output)
    info = _summary(scene, output)
    if as_json:
        echo_json(info)
    else:
        click.echo(f"{output}: {info['low_level_faps']} FAPs, {info['visemes']} visemes, "
                   f"{info['expressions']} expressions")


@click.command("simplify")
@click.argument("scene_file", metavar="SCENE", type=InputPath(path_type=Path))
@click.option("--target", required=True, type=click.IntRange(min=4),
              help="Wanted vertex count of the largest mesh (the skin).")
@output_option("Output scene: .wrl, .wrl.gz or .bt.", path_type=Path)
@click.option("--uv", is_flag=True, help="Add an xatlas texture atlas (texCoord) to the decimated mesh.")
@json_option
@quiet_option
def simplify(scene_file: Path, target: int, output: Path, uv: bool, as_json: bool, quiet: bool) -> None:
    """Decimate a face model, keeping its FaceDefTables valid and its feature points on the mesh."""
    from .. import scene as _scene
    from ..authoring import simplify_scene

    sc = _scene.load(scene_file)
    small = simplify_scene(sc, target, uv=uv)
    _scene.save(small, output)
    info = _summary(small, output)
    if as_json:
        echo_json(info)
    else:
        sizes = ", ".join(f"{k} {v}" for k, v in info["meshes"].items())
        click.echo(f"{output}: {sizes}")
