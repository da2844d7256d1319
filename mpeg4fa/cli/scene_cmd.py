"""``mpeg4fa scene convert IN OUT``: VRML97 ⇄ BIFS text (BT), gzip or not, optionally into the BIFS-typed form
GPAC's MP4Box encodes (DECISIONS.md D18)."""

from __future__ import annotations

import click


@click.group("scene")
def scene() -> None:
    """Scene file tools."""


@scene.command("convert")
@click.argument("src", metavar="IN", type=click.Path(dir_okay=False))
@click.argument("out", metavar="OUT", type=click.Path(dir_okay=False))
@click.option("--bifs", is_flag=True,
              help="Rewrite into the BIFS-typed form (D18): FaceDefMesh names the Shape, geometry inside a Shape, "
                   "one OrderedGroup at the top of BT.")
@click.option("--format", "fmt", type=click.Choice(["auto", "vrml", "bt"]), default="auto", show_default=True,
              help="Output format (auto: from OUT's suffix, .wrl/.wrl.gz/.wrz or .bt/.bt.gz).")
@click.option("--scene-format", type=click.Choice(["auto", "vrml", "bt"]), default="auto", show_default=True,
              help="Input format (D9: auto detects the '#VRML V2.0 utf8' header, else BT).")
@click.option("--strict-bifs", is_flag=True, help="Read with strict_bifs: D17 aliases and node-type findings "
              "are errors (D17, D18).")
@click.option("-q", "--quiet", is_flag=True, help="Do not print the reader's warnings.")
def convert(src: str, out: str, bifs: bool, fmt: str, scene_format: str, strict_bifs: bool, quiet: bool) -> None:
    """Convert scene IN to OUT (VRML97 or BT by OUT's suffix; '.gz' compresses).

    Without --bifs the scene is written as it is (only the syntax changes); with --bifs it is rewritten into
    the form MP4Box accepts, which decodes exactly as the input.  Exit 2 on bad input (no output written).
    """
    from ..scene import load, save
    from ..scene.writer import format_for_path

    out_fmt = format_for_path(out)[0] if fmt == "auto" else fmt
    sc = load(src, format=scene_format, strict_bifs=strict_bifs)
    if not quiet:
        for d in sc.diagnostics:
            click.echo(str(d), err=True)
    save(sc, out, format=out_fmt, bifs=bifs)
    if not quiet and not bifs and out_fmt == "bt":
        from ..scene import ndt

        roots = sc.roots
        if len(roots) != 1 or "SFTopNode" not in ndt.ndts_of(roots[0].type):
            click.echo(f"{out}: note: {len(roots)} top-level node(s) and no Group/OrderedGroup holding them; "
                       "GPAC's MP4Box needs one (write with --bifs, D18)", err=True)
