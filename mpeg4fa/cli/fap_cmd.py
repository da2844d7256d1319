"""``mpeg4fa fap``: FAP stream tools (DECISIONS.md D10, D14)."""

from __future__ import annotations

import click

from ._common import InputPath, OutputPath, echo_json, format_option, json_option, plural, quiet_option
from ._decoding import decoding_options
from ._fba import fba_write_options


@click.group()
def fap() -> None:
    """FAP stream tools: rewrite .fap dialect files canonically, convert to and from FBA bitstreams."""


@fap.command("convert")
@click.argument("in_path", metavar="IN", type=InputPath())
@click.argument("out_path", metavar="OUT", type=OutputPath(dir_okay=False))
@decoding_options("stream")
@click.option("--strict", is_flag=True, help="Same as --range-check strict.")
@format_option("Output format (default: fba for a .fba suffix, else fap).", type=click.Choice(["fap", "fba"]),
               default=None)
@fba_write_options
@click.option("--reconstructed", type=OutputPath(dir_okay=False), default=None,
              help="FBA output: also write the dequantised stream the decoder will see as this .fap file.")
@json_option
@quiet_option
def convert(in_path: str, out_path: str, decoding, strict: bool, fmt: str | None, quant: int,
            intra_every: int | None, reconstructed: str | None, as_json: bool, quiet: bool) -> None:
    """Read IN (any .fap dialect: Xface, Greta, VREng, visage; or an FBA bitstream, recognised by its start
    code) and write OUT as canonical version 2.1 .fap (68-token masks, LF, FAP 1 as 4 values) or, for a .fba
    suffix or --format fba, as an FBA bitstream (D15; --quant, --intra-every).  Warnings go to stderr; OUT is
    written atomically."""
    import os

    from ..fba.streams import read_stream, stream_format, write_stream

    read_opts = decoding.stream()
    if strict:
        read_opts["range_check"] = "strict"
    alphabet_defaults, v20_divisor = read_opts["alphabet_defaults"], read_opts["v20_divisor"]
    s = read_stream(in_path, **read_opts)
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
        if as_json:
            echo_json({"output": out_path, "format": "fba", "frames": rec.n_frames, "fps": rec.fps,
                       "fap_quant": quant, "bytes": size, "bit_rate": rate,
                       "warnings": [str(w) for w in list(s.warnings) + list(rec.warnings)]})
        else:
            click.echo(f"wrote {out_path}: {rec.n_frames} frames at {rec.fps:g} fps, FBA bitstream, fap_quant "
                       f"{quant}, {size} bytes ({rate:.0f} bit/s)", err=True)
        return
    write_stream(s, out_path, fmt="fap")
    note = ""
    if s.version == "2.0" and v20_divisor != 1:
        note = f"; version-2.0 values divided by {v20_divisor:g}"
    if as_json:
        echo_json({"output": out_path, "format": "fap", "frames": s.n_frames, "fps": s.fps, "read_version": s.version,
                   "warnings": [str(w) for w in s.warnings]})
    else:
        click.echo(f"wrote {out_path}: {s.n_frames} frames at {s.fps:g} fps, version 2.1 "
                   f"(read {in_path} as version {s.version}{note}; {plural(len(s.warnings), 'warning')})", err=True)
