"""``mpeg4fa scene convert IN OUT``: VRML97 ⇄ BIFS text (BT), gzip or not, optionally into the BIFS-typed form
GPAC's MP4Box encodes (DECISIONS.md D18)."""

from __future__ import annotations

import click

from ._common import InputPath, OutputPath, echo_json, format_option, json_option, quiet_option
from ._decoding import decoding_options


@click.group("scene")
def scene() -> None:
    """Scene file tools."""


@scene.command("convert")
@click.argument("src", metavar="IN", type=InputPath())
@click.argument("out", metavar="OUT", type=OutputPath(dir_okay=False))
@click.option("--bifs", is_flag=True,
              help="Rewrite into the BIFS-typed form (D18): FaceDefMesh names the Shape, geometry inside a Shape, "
                   "one OrderedGroup at the top of BT.")
@format_option("Output format (auto: from OUT's suffix, .wrl/.wrl.gz/.wrz or .bt/.bt.gz).",
               type=click.Choice(["auto", "vrml", "bt"]), default="auto", show_default=True)
@decoding_options("scene")
@json_option
@quiet_option
def convert(src: str, out: str, bifs: bool, fmt: str, decoding, as_json: bool, quiet: bool) -> None:
    """Convert scene IN to OUT (VRML97 or BT by OUT's suffix; '.gz' compresses).

    Without --bifs the scene is written as it is (only the syntax changes); with --bifs it is rewritten into
    the form MP4Box accepts, which decodes exactly as the input.  Exit 2 on bad input (no output written).
    """
    from ..scene import load, save
    from ..scene.writer import format_for_path

    out_fmt = format_for_path(out)[0] if fmt == "auto" else fmt
    sc = load(src, format=decoding.get("scene_format"), strict_bifs=decoding.get("strict_bifs"))
    if not quiet:
        for d in sc.diagnostics:
            click.echo(str(d), err=True)
    save(sc, out, format=out_fmt, bifs=bifs)
    if as_json:
        echo_json({"output": out, "format": out_fmt, "bifs": bifs, "warnings": [str(d) for d in sc.diagnostics]})
    if not quiet and not bifs and out_fmt == "bt":
        from ..scene import ndt

        roots = sc.roots
        if len(roots) != 1 or "SFTopNode" not in ndt.ndts_of(roots[0].type):
            click.echo(f"{out}: note: {len(roots)} top-level node(s) and no Group/OrderedGroup holding them; "
                       "GPAC's MP4Box needs one (write with --bifs, D18)", err=True)
