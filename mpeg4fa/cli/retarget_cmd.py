"""``mpeg4fa retarget``: FAP streams <-> ARKit weights, Oculus visemes, Rhubarb cues; animate an avatar GLB
(issue 24; docs/rigs.md)."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import echo_json, json_option


def _out_format(output: str, fmt: str | None, allowed: tuple[str, ...]) -> str:
    if fmt:
        if fmt not in allowed:
            raise click.UsageError(f"--format {fmt}: expected one of {', '.join(allowed)}")
        return fmt
    suf = Path(output).suffix.lower().lstrip(".")
    if suf in allowed:
        return suf
    raise click.UsageError(f"cannot tell the output format of {output!r}: use --format ({', '.join(allowed)})")


@click.command("retarget")
@click.argument("input", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Output file.")
@click.option("--to", "to", type=click.Choice(["arkit", "oculus", "rhubarb"]), default=None,
              help="FAP stream -> ARKit weights (CSV/JSON), Oculus viseme weights (JSON), Rhubarb cues (TSV/JSON).")
@click.option("--from", "from_", type=click.Choice(["arkit", "oculus", "rhubarb"]), default=None,
              help="ARKit capture (CSV/JSON), viseme weights or timeline (Oculus/Azure/Polly JSON) or Rhubarb "
                   "cues -> FAP stream (.fap).")
@click.option("--onto", type=click.Path(exists=True, dir_okay=False),
              help="Add the stream's weight animation to this GLB (morph targets with ARKit or Oculus names).")
@click.option("--map", "map_file", type=click.Path(dir_okay=False),
              help="Your own mapping TOML: its rows replace the shipped ones (facedefs/rigs/<rig>.toml).")
@click.option("--format", "fmt", default=None, help="Output format: csv|json (arkit), json (oculus), tsv|json "
              "(rhubarb); default: from the suffix.")
@click.option("--viseme-format", type=click.Choice(["auto", "oculus", "azure", "polly"]), default="auto",
              show_default=True, help="--from oculus: the viseme file's kind.")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=25.0, show_default=True,
              help="Frame rate of the FAP stream written (--from).")
@click.option("--capture-fps", type=click.FloatRange(min=0, min_open=True), default=60.0, show_default=True,
              help="Frame rate counted by Live Link Face timecodes (HH:MM:SS:FF.fff).")
@click.option("--highlevel", is_flag=True, help="--from oculus/rhubarb: write FAP 1 visemes, not low-level FAPs.")
@click.option("--lenient", is_flag=True, help="Clamp weights into 0..1 and repair NaN with a warning.")
@json_option
@click.option("-q", "--quiet", is_flag=True, help="Do not print warnings.")
def retarget(input, output, to, from_, onto, map_file, fmt, viseme_format, fps, capture_fps, highlevel, lenient,
             as_json, quiet):
    """Convert between FAP streams and rigs: ``--to`` (FAP stream INPUT), ``--from`` (rig file INPUT ->
    .fap) or ``--onto AVATAR.glb`` (FAP stream INPUT -> animated GLB)."""
    from .. import rigs
    from ..errors import Diagnostic

    if sum(x is not None for x in (to, from_, onto)) != 1:
        raise click.UsageError("give exactly one of --to, --from, --onto")
    diags: list[Diagnostic] = []
    summary: dict = {"output": output}
    if from_ is not None:
        from ..fap import write_fap

        if from_ == "arkit":
            rig = rigs.load_rig("arkit", map_file)
            curves = rigs.read_arkit(input, lenient=lenient, fps=capture_fps)
        else:
            from ..rigs.visemes import read_rhubarb, read_visemes

            rig = rigs.load_rig("oculus", None if from_ == "rhubarb" else map_file)
            if from_ == "rhubarb":
                curves = read_rhubarb(input, rigs.load_cues(map_file), fps=fps)
            else:
                curves = read_visemes(input, rig, fps=fps, lenient=lenient, format=viseme_format)
        diags += curves.warnings
        if curves.n_frames == 0:
            from ..errors import ParseError

            raise ParseError("no frames (nothing to convert)", source=str(input))
        stream = rigs.curves_to_stream(curves, rig, fps=fps, highlevel=highlevel)
        write_fap(stream, output)
        summary.update(frames=stream.n_frames, fps=fps, faps=[j + 1 for j in range(68) if stream.mask[:, j].any()])
    else:
        from ..fba.streams import read_stream as read_fap   # .fap or an FBA bitstream (by its start code)

        stream = read_fap(input, lenient=lenient)
        diags += stream.warnings
        if onto is not None:
            from ..rigs.glb import animate_onto

            rig_list = [rigs.load_rig("arkit", map_file), rigs.load_rig("oculus")]
            curves = {r.name: rigs.stream_to_curves(stream, r) for r in rig_list}
            summary.update(animate_onto(onto, curves, rig_list, output, diags))
        elif to == "arkit":
            rig = rigs.load_rig("arkit", map_file)
            curves = rigs.stream_to_curves(stream, rig)
            kind = _out_format(output, fmt, ("csv", "json"))
            (rigs.write_arkit_csv if kind == "csv" else
             lambda c, p, f: rigs.write_weight_json(c, p, f, "arkit"))(curves, output, stream.fps)
            summary.update(frames=curves.n_frames, format=kind)
        elif to == "oculus":
            from ..rigs.visemes import write_oculus_json

            _out_format(output, fmt, ("json",))
            rig = rigs.load_rig("oculus", map_file)
            curves = rigs.stream_to_curves(stream, rig)
            write_oculus_json(curves, output, stream.fps)
            summary.update(frames=curves.n_frames, format="json")
        else:
            from ..rigs.visemes import cue_track, write_rhubarb

            kind = _out_format(output, fmt, ("tsv", "json"))
            rig = rigs.load_rig("oculus")
            curves = rigs.stream_to_curves(stream, rig)
            cues = cue_track(curves.weights, curves.times, rigs.load_cues(map_file), stream.fps)
            write_rhubarb(cues, output, kind)
            summary.update(cues=len(cues), format=kind)
    if not quiet:
        for d in diags:
            click.echo(str(d), err=True)
    if as_json:
        echo_json({**summary, "warnings": [str(d) for d in diags]})
    elif not quiet:
        click.echo(f"wrote {output}", err=True)
