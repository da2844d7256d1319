"""``mpeg4fa conformance [DIR] [--decoder CMD] [--json] [-k REGEX]``: run the conformance suite."""

from __future__ import annotations

import click

from ._common import InputPath, console, echo_json, json_option, plural, progress, progress_option, quiet_option
from ._decoding import decoding_options


@click.command("conformance")
@click.argument("directory", required=False, type=InputPath(folder=True))
@click.option("--decoder", "decoder", default=None, metavar="CMD",
              help="External decoder command with placeholders {scene} {stream} {out} {options}, e.g. "
                   "'mydec {scene} {stream} {out}'. Use 'mpeg4fa-cli' for mpeg4fa's own decode command. "
                   "Default: mpeg4fa in-process.")
@click.option("-k", "select", default=None, metavar="REGEX", help="Run only the cases whose name matches.")
@click.option("--timeout", default=120.0, show_default=True, help="Seconds per case for an external decoder.")
@click.option("--failures-only", is_flag=True, help="List only the cases that did not pass.")
@decoding_options("scene", "model", "stream", "decode")
@progress_option
@json_option
@quiet_option
def conformance(directory: str | None, decoder: str | None, select: str | None, timeout: float,
                failures_only: bool, decoding, show_progress: bool, as_json: bool, quiet: bool) -> None:
    """Run every conformance case (DIR: a suite or case folder; default: the bundled suite) and print a
    table of case, clause, result and max error, then totals.  Exit status 1 if any case fails.

    A decoder option given here (--beyond clamp, ...) is laid over every case's own options: a decoder
    configured otherwise than a case says should fail it."""
    from .. import conformance as conform

    if decoder == "mpeg4fa-cli":
        decoder = conform.MPEG4FA_CLI
    cases = conform.find_cases(directory, select)
    if not cases:
        raise click.UsageError("no conformance cases found" + (f" matching {select!r}" if select else ""))
    override = decoding.explicit() or None
    results = [conform.run_case(c, decoder, override=override, timeout=timeout)
               for c in progress(cases, len(cases), "conformance", enabled=show_progress and not quiet)]
    tot = conform.totals(results)
    if as_json:
        echo_json({"decoder": decoder or "mpeg4fa (in-process)", "totals": tot,
                   "cases": [r.as_dict() for r in results]})
    else:
        from rich.markup import escape
        from rich.table import Table

        table = Table(title=f"conformance: {decoder or 'mpeg4fa (in-process)'}")
        for col in ("case", "clause", "result", "max error", "note"):
            table.add_column(col, justify="right" if col == "max error" else "left", overflow="fold")
        style = {"pass": "green", "fail": "red", "error": "magenta"}
        for r in results:
            if failures_only and r.ok:
                continue
            err = "" if r.max_error is None else f"{r.max_error:.2e}"
            table.add_row(escape(r.name), escape(r.clause), f"[{style.get(r.status, 'default')}]{r.status}[/]", err,
                          escape(r.message[:300]))
        con = console()
        if not con.is_terminal:
            con.width = 160
        con.print(table)
        con.print(f"{plural(tot['total'], 'case')}: {tot['pass']} passed, {tot['fail']} failed, {plural(tot['error'], 'error')}")
    if tot["pass"] != tot["total"]:
        raise click.exceptions.Exit(1)
