"""``mpeg4fa fap``: FAP stream tools (DECISIONS.md D10, D14)."""

from __future__ import annotations

import click

from ._common import InputPath, plural

RANGE_CHOICES = click.Choice(["default", "strict", "lenient"])


@click.group()
def fap() -> None:
    """FAP stream tools: rewrite .fap dialect files canonically."""


@fap.command("convert")
@click.argument("in_path", metavar="IN", type=InputPath())
@click.argument("out_path", metavar="OUT", type=click.Path(dir_okay=False))
@click.option("--lenient", is_flag=True,
              help="Turn the recoverable problems of D14.10 into warnings (truncated last record dropped, "
                   "extra value tokens and a 69th mask token ignored).")
@click.option("--v20-divisor", type=float, default=1.0, show_default=True,
              help="Divide the low-level values of version-2.0 files by this (20 reproduces VREng, D14).")
@click.option("--range-check", type=RANGE_CHOICES, default="default", show_default=True,
              help="D10: strict = values outside the documented range are errors; lenient = values beyond "
                   "the bitstream limit are warnings too.")
@click.option("--strict", is_flag=True, help="Same as --range-check strict.")
@click.option("-q", "--quiet", is_flag=True, help="Do not print warnings.")
def convert(in_path: str, out_path: str, lenient: bool, v20_divisor: float, range_check: str, strict: bool,
            quiet: bool) -> None:
    """Read IN (any .fap dialect: Xface, Greta, VREng, visage) and write OUT as canonical version 2.1
    (68-token masks, LF, FAP 1 as 4 values).  Warnings go to stderr; OUT is written atomically."""
    from ..fap import read_fap, write_fap

    s = read_fap(in_path, lenient=lenient, range_check="strict" if strict else range_check,
                 v20_divisor=v20_divisor)
    if not quiet:
        for w in s.warnings:
            click.echo(str(w), err=True)
    write_fap(s, out_path)
    note = ""
    if s.version == "2.0" and v20_divisor != 1:
        note = f"; version-2.0 values divided by {v20_divisor:g}"
    click.echo(f"wrote {out_path}: {s.n_frames} frames at {s.fps:g} fps, version 2.1 "
               f"(read {in_path} as version {s.version}{note}; {plural(len(s.warnings), 'warning')})", err=True)
