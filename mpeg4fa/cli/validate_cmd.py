"""``mpeg4fa validate``: lint a face model (and optionally a stream against it)."""

from __future__ import annotations

import click

from ._common import InputPath, echo_json, json_option, plural, quiet_option
from ._decoding import decoding_options


@click.command()
@click.argument("scene", required=False, type=InputPath())
@click.option("--stream", "stream", type=InputPath(), help="Also check this .fap against the model.")
@json_option
@click.option("--strict", is_flag=True, help="Exit 1 when there are warnings.")
@click.option("--select", default=None, help="Only these codes or prefixes (comma-separated, e.g. FDP,MOT003).")
@click.option("--ignore", default=None, help="Drop these codes or prefixes.")
@click.option("--no-motion", is_flag=True, help="Skip the decode-based motion checks (MOT*).")
@decoding_options("stream", include=("face", "strict_bifs"))
@click.option("--list-codes", is_flag=True, help="List every finding code and exit.")
@click.option("--info/--no-info", "show_info", default=False, help="Show info-level findings in text output.")
@quiet_option
def validate(scene, stream, as_json, strict, select, ignore, no_motion, decoding, list_codes, show_info,
             quiet) -> None:
    """Check face model SCENE (the default model when omitted) for authoring problems.

    Exit status: 0 clean, 1 warnings under --strict, 2 errors.
    """
    from ..validate import CODES, exit_status
    from ..validate import validate as run

    if list_codes:
        if as_json:
            echo_json([{"code": c.code, "severity": c.severity, "title": c.title} for c in CODES.values()])
        else:
            for c in CODES.values():
                click.echo(f"{c.code}  {c.severity:7s}  {c.title}")
        return
    if scene is None:
        from ..model import default_model_path

        scene = str(default_model_path())
    findings = run(scene, stream=stream, select=select, ignore=ignore, motion=not no_motion,
                   face=decoding.get("face"), strict_bifs=decoding.get("strict_bifs"),
                   stream_options=decoding.stream())
    if as_json:
        echo_json([f.as_dict() for f in findings])
    else:
        shown = [f for f in findings if show_info or f.severity != "info"]
        current = None
        for f in shown:
            if f.source != current:
                current = f.source
                click.echo(click.style(current, bold=True))
            loc = f"{f.line}:{f.col}" if f.line is not None else "-"
            hint = f"  (hint: {f.hint})" if f.hint else ""
            click.echo(f"  {loc:>9s}  {f.severity:7s} {f.code}  {f.message}{hint}")
        counts = {s: sum(1 for f in findings if f.severity == s) for s in ("error", "warning", "info")}
        if not quiet:
            click.echo(f"{plural(counts['error'], 'error')}, {plural(counts['warning'], 'warning')}, "
                       f"{plural(counts['info'], 'note')}", err=True)
    click.get_current_context().exit(exit_status(findings, strict))
