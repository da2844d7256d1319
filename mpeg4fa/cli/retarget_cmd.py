"""``mpeg4fa retarget``: FAP streams <-> ARKit weights, Oculus visemes, Rhubarb cues; animate an avatar GLB
(issue 24; docs/rigs.md)."""

from __future__ import annotations

import click

from ._common import InputPath, echo_json, format_option, json_option, output_option, quiet_option
from ._decoding import decoding_options


@click.command("retarget")
@click.argument("input", type=InputPath())
@output_option("Output file.")
@click.option("--to", "to", type=click.Choice(["arkit", "oculus", "rhubarb"]), default=None,
              help="FAP stream -> ARKit weights (CSV/JSON), Oculus viseme weights (JSON), Rhubarb cues (TSV/JSON).")
@click.option("--from", "from_", type=click.Choice(["arkit", "oculus", "rhubarb"]), default=None,
              help="ARKit capture (CSV/JSON), viseme weights or timeline (Oculus/Azure/Polly JSON) or Rhubarb "
                   "cues -> FAP stream (.fap).")
@click.option("--onto", type=InputPath(),
              help="Add the stream's weight animation to this GLB (morph targets with ARKit or Oculus names).")
@click.option("--map", "map_file", type=InputPath(),
              help="Your own mapping TOML: its rows replace the shipped ones (facedefs/rigs/<rig>.toml).")
@format_option("Output format: csv|json (arkit), json (oculus), tsv|json (rhubarb); default: from the suffix.",
               default=None)
@click.option("--viseme-format", type=click.Choice(["auto", "oculus", "azure", "polly"]), default="auto",
              show_default=True, help="--from oculus: the viseme file's kind.")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=25.0, show_default=True,
              help="Frame rate of the FAP stream written (--from).")
@click.option("--capture-fps", type=click.FloatRange(min=0, min_open=True), default=60.0, show_default=True,
              help="Frame rate counted by Live Link Face timecodes (HH:MM:SS:FF.fff).")
@click.option("--highlevel", is_flag=True, help="--from oculus/rhubarb: write FAP 1 visemes, not low-level FAPs.")
@decoding_options("stream")
@json_option
@quiet_option
def retarget(input, output, to, from_, onto, map_file, fmt, viseme_format, fps, capture_fps, highlevel, decoding,
             as_json, quiet):
    """Convert between FAP streams and rigs: ``--to`` (FAP stream INPUT), ``--from`` (rig file INPUT ->
    .fap) or ``--onto AVATAR.glb`` (FAP stream INPUT -> animated GLB).  --lenient also clamps rig weights into
    0..1 and repairs NaN, with a warning."""
    from ..rigs.retarget import retarget_file

    summary, diags = retarget_file(input, output, to=to, from_=from_, onto=onto, map_file=map_file, fmt=fmt,
                                   viseme_format=viseme_format, fps=fps, capture_fps=capture_fps,
                                   highlevel=highlevel, lenient=decoding.get("lenient"),
                                   read_options={k: v for k, v in decoding.stream().items() if k != "lenient"})
    if not quiet:
        for d in diags:
            click.echo(str(d), err=True)
    if as_json:
        echo_json({**summary, "warnings": [str(d) for d in diags]})
    elif not quiet:
        click.echo(f"wrote {output}", err=True)
