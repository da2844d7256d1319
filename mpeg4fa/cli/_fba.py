"""Click options for FBA bitstreams (DECISIONS.md D15), shared by the commands that read or write streams."""

from __future__ import annotations

import click


def fba_read_options(f):
    """``--alphabet-defaults`` and ``--legacy-start-codes`` (D15), passed as ``alphabet_defaults`` and
    ``legacy_start_codes``."""
    f = click.option("--legacy-start-codes", type=click.Choice(["accept", "refuse"]), default="accept",
                     show_default=True,
                     help="FBA bitstreams: legacy start codes 0x101/0x103 accepted with a warning, or refused "
                          "(D15).")(f)
    f = click.option("--alphabet-defaults", type=click.Choice(["per_intra", "once"]), default="per_intra",
                     show_default=True,
                     help="FBA bitstreams: default alphabets recomputed at every intra plane, or installed once "
                          "(VIS-DEC behaviour; D15).")(f)
    return f


#: the writers' default fap_quant, mpeg4fa.fba.tables.DEFAULT_QUANT (a literal here, so that the option
#: tables import no numpy; tests/test_fba_cli.py checks that the two agree)
DEFAULT_QUANT = 16


def fba_write_options(f):
    """``--quant`` and ``--intra-every`` for bitstream output."""
    f = click.option("--intra-every", type=click.IntRange(1), default=None,
                     help="FBA output: planes between intra planes (default: one per second).")(f)
    f = click.option("--quant", type=click.IntRange(0, 31), default=DEFAULT_QUANT, show_default=True,
                     help="FBA output: fap_quant 0..31, scaling each FAP's quantiser step (1: the standard's steps, "
                          "near-lossless; 0 = steps of 1 unit).")(f)
    return f
