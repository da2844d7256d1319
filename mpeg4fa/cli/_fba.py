"""Click options for FBA bitstreams (DECISIONS.md D15), shared by the commands that read or write streams."""

from __future__ import annotations

import click


def fba_read_options(f):
    """``--alphabet-defaults`` and ``--legacy-start-codes`` (D15) from the one options table
    (:data:`mpeg4fa.options.OPTIONS`), passed as ``alphabet_defaults`` and ``legacy_start_codes``."""
    from .. import options as _options
    from ._decoding import click_option

    for name in ("legacy_start_codes", "alphabet_defaults"):
        f = click_option(_options.OPTIONS[name])(f)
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
