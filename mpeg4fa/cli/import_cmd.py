"""``mpeg4fa import``: CANDIDE-3, Xface and mesh+landmark models → MPEG-4 face scenes, then validated."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import InputPath, echo_json, json_option, output_option, plural, quiet_option


def _finish(scene, out: str, notes: list[str], as_json: bool, extra: dict | None = None) -> None:
    from ..scene import save
    from ..validate import validate

    save(scene, out)
    findings = validate(Path(out))
    errors = [f for f in findings if f.severity == "error"]
    warnings = [f for f in findings if f.severity == "warning"]
    if as_json:
        echo_json({"written": out, "notes": notes, **(extra or {}),
                   "findings": [f.as_dict() for f in findings if f.severity != "info"]})
    else:
        click.echo(f"wrote {out}")
        for n in notes:
            click.echo(f"  note: {n}")
        for f in errors + warnings:
            click.echo(f"  {f}")
        click.echo(f"validate: {plural(len(errors), 'error')}, {plural(len(warnings), 'warning')} "
                   f"({len(findings) - len(errors) - len(warnings)} notes; `mpeg4fa validate {out} --info`)")
    if errors:
        click.get_current_context().exit(2)


@click.group(name="import")
def import_() -> None:
    """Import a face model made elsewhere as an MPEG-4 face scene (VRML97 .wrl or BT .bt)."""


@import_.command("candide")
@click.argument("wfm", type=InputPath())
@output_option("Output scene (.wrl, .wrl.gz, .bt).")
@click.option("--shape", "shapes", multiple=True, metavar="NAME=VALUE", help="Apply a shape unit (repeatable).")
@json_option
@quiet_option
def candide(wfm: str, output: str, shapes: tuple[str, ...], as_json: bool, quiet: bool) -> None:
    """CANDIDE-3 .wfm: animation units become FaceDefTables, shape units are options."""
    from ..errors import ValidationError
    from ..importers.candide import import_candide

    values = {}
    for s in shapes:
        name, sep, value = s.rpartition("=")
        try:
            if not sep:
                raise ValueError
            values[name.strip()] = float(value)
        except ValueError:
            raise ValidationError(f"--shape {s!r}: expected NAME=VALUE") from None
    scene, rep = import_candide(wfm, shape=values)
    notes = rep.notes + [f"FAP {f}: {', '.join(u)}" for f, u in sorted(rep.tables.items())]
    _finish(scene, output, notes, as_json, {"tables": {str(k): v for k, v in rep.tables.items()}})


@import_.command("xface")
@click.argument("fdp", type=InputPath())
@output_option("Output scene (.wrl, .wrl.gz, .bt).")
@click.option("--mesh", type=InputPath(), help="Mesh file instead of the FDP's Rest mesh.")
@click.option("--check", is_flag=True, help="Report the residual against a direct raised-cosine evaluation.")
@json_option
@quiet_option
def xface(fdp: str, output: str, mesh: str | None, check: bool, as_json: bool, quiet: bool) -> None:
    """Xface FDP XML with its meshes: raised-cosine influences become FaceDefTables."""
    from ..importers.xface import import_xface, residual

    imp = import_xface(fdp, mesh)
    extra = {}
    notes = list(imp.notes)
    if check:
        faps = sorted({i.fap for p in imp.fdp.points for i in p.influences})
        res = max((residual(imp, {f: 512.0}) for f in faps), default=0.0)
        extra["residual"] = res
        notes.append(f"--check: largest residual over {len(faps)} FAPs at 512 units: {res:.3g} model units")
    _finish(imp.scene, output, notes, as_json, extra)


@import_.command("obj")
@click.argument("mesh", type=InputPath())
@click.option("--landmarks", default="mediapipe", show_default=True,
              help="Built-in map name (mediapipe) or a JSON/TOML feature-point map file.")
@output_option("Output scene (.wrl, .wrl.gz, .bt).")
@json_option
@quiet_option
def obj(mesh: str, landmarks: str, output: str, as_json: bool, quiet: bool) -> None:
    """Any mesh (OBJ/PLY/glTF) plus a feature-point map, made animatable by the authoring pipeline."""
    from ..importers.landmarks import import_mesh

    scene, estimated = import_mesh(mesh, landmarks)
    _finish(scene, output, [f"estimated feature points: {' '.join(estimated)}"], as_json,
            {"estimated": estimated})
