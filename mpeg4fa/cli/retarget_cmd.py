"""``mpeg4fa retarget``: FAP streams <-> ARKit weights, Oculus visemes, Rhubarb cues; animate an avatar GLB
(issue 24; docs/rigs.md)."""

from __future__ import annotations

import click

from ._common import echo_json, json_option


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
    from ..rigs.retarget import retarget_file

    summary, diags = retarget_file(input, output, to=to, from_=from_, onto=onto, map_file=map_file, fmt=fmt,
                                   viseme_format=viseme_format, fps=fps, capture_fps=capture_fps,
                                   highlevel=highlevel, lenient=lenient)
    if not quiet:
        for d in diags:
            click.echo(str(d), err=True)
    if as_json:
        echo_json({**summary, "warnings": [str(d) for d in diags]})
    elif not quiet:
        click.echo(f"wrote {output}", err=True)
