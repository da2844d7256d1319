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


def fba_write_options(f):
    """``--quant`` and ``--intra-every`` for bitstream output."""
    f = click.option("--intra-every", type=click.IntRange(1), default=None,
                     help="FBA output: planes between intra planes (default: one per second).")(f)
    f = click.option("--quant", type=click.IntRange(0, 31), default=1, show_default=True,
                     help="FBA output: fap_quant 0..31, scaling each FAP's quantiser step (0 = steps of 1 unit).")(f)
    return f
