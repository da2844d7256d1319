"""``mpeg4fa fap``: FAP stream tools (DECISIONS.md D10, D14)."""

from __future__ import annotations

import click

from ._common import InputPath, plural
from ._fba import fba_read_options, fba_write_options

RANGE_CHOICES = click.Choice(["default", "strict", "lenient"])


@click.group()
def fap() -> None:
    """FAP stream tools: rewrite .fap dialect files canonically, convert to and from FBA bitstreams."""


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
@click.option("--format", "fmt", type=click.Choice(["fap", "fba"]), default=None,
              help="Output format (default: fba for a .fba suffix, else fap).")
@fba_write_options
@fba_read_options
@click.option("--reconstructed", type=click.Path(dir_okay=False), default=None,
              help="FBA output: also write the dequantised stream the decoder will see as this .fap file.")
@click.option("-q", "--quiet", is_flag=True, help="Do not print warnings.")
def convert(in_path: str, out_path: str, lenient: bool, v20_divisor: float, range_check: str, strict: bool,
            fmt: str | None, quant: int, intra_every: int | None, alphabet_defaults: str, legacy_start_codes: str,
            reconstructed: str | None, quiet: bool) -> None:
    """Read IN (any .fap dialect: Xface, Greta, VREng, visage; or an FBA bitstream, recognised by its start
    code) and write OUT as canonical version 2.1 .fap (68-token masks, LF, FAP 1 as 4 values) or, for a .fba
    suffix or --format fba, as an FBA bitstream (D15; --quant, --intra-every).  Warnings go to stderr; OUT is
    written atomically."""
    import os

    from ..fba.streams import read_stream, stream_format, write_stream

    s = read_stream(in_path, lenient=lenient, range_check="strict" if strict else range_check,
                    v20_divisor=v20_divisor, alphabet_defaults=alphabet_defaults,
                    legacy_start_codes=legacy_start_codes)
    if not quiet:
        for w in s.warnings:
            click.echo(str(w), err=True)
    out_fmt = stream_format(out_path, fmt)
    if out_fmt == "fba":
        rec = write_stream(s, out_path, fmt="fba", quant=quant, intra_every=intra_every,
                           alphabet_defaults=alphabet_defaults, reconstructed=reconstructed)
        size = os.path.getsize(out_path)
        rate = 8.0 * size / rec.duration if rec.duration else 0.0
        if not quiet:
            for w in rec.warnings:
                click.echo(str(w), err=True)
        click.echo(f"wrote {out_path}: {rec.n_frames} frames at {rec.fps:g} fps, FBA bitstream, fap_quant {quant}, "
                   f"{size} bytes ({rate:.0f} bit/s)", err=True)
        return
    write_stream(s, out_path, fmt="fap")
    note = ""
    if s.version == "2.0" and v20_divisor != 1:
        note = f"; version-2.0 values divided by {v20_divisor:g}"
    click.echo(f"wrote {out_path}: {s.n_frames} frames at {s.fps:g} fps, version 2.1 "
               f"(read {in_path} as version {s.version}{note}; {plural(len(s.warnings), 'warning')})", err=True)
