"""``mpeg4fa spec``: look up rows of the standard's tables."""

from __future__ import annotations

import dataclasses
from typing import Any

import click

from .. import spec as S
from ._common import echo_json, json_option, quiet_option


def _row(obj) -> dict:
    return dataclasses.asdict(obj)


def _print_row(title: str, row: dict, as_json: bool) -> None:
    if as_json:
        echo_json(row)
        return
    click.echo(title)
    width = max(len(k) for k in row)
    for key, value in row.items():
        if isinstance(value, (tuple, list)):
            value = " ".join(str(v) for v in value)
        click.echo(f"  {key.ljust(width)}  {value if value not in (None, '') else '-'}")


@click.group()
def spec() -> None:
    """Look up the standard's tables: FAPs, feature points, visemes, expressions, groups."""


@spec.command("fap")
@click.argument("key")
@json_option
@quiet_option
def spec_fap(key: str, as_json: bool, quiet: bool) -> None:
    """Show FAP KEY (number 1..68 or name)."""
    f = S.fap(key)
    row = _row(f)
    if not f.is_high_level:
        lo, hi = f.documented_range
        row["documented_range"] = [lo, hi]
        row["bitstream_limit"] = f.bitstream_limit
    _print_row(f"FAP {f.id} {f.name}", row, as_json)


@spec.command("fp")
@click.argument("label")
@json_option
@quiet_option
def spec_fp(label: str, as_json: bool, quiet: bool) -> None:
    """Show feature point LABEL (e.g. 3.1)."""
    p = S.feature_point(label)
    _print_row(f"feature point {p.label}", _row(p), as_json)


@spec.command("viseme")
@click.argument("number", type=int)
@json_option
@quiet_option
def spec_viseme(number: int, as_json: bool, quiet: bool) -> None:
    """Show viseme NUMBER (0..14)."""
    v = S.viseme(number)
    _print_row(f"viseme {v.number} {v.label}", _row(v), as_json)


@spec.command("expression")
@click.argument("number", type=int)
@json_option
@quiet_option
def spec_expression(number: int, as_json: bool, quiet: bool) -> None:
    """Show expression NUMBER (0..6)."""
    e = S.expression(number)
    _print_row(f"expression {e.number} {e.name}", _row(e), as_json)


@spec.command("list")
@click.argument("table", type=click.Choice(["faps", "fps", "visemes", "expressions", "groups"]))
@json_option
@quiet_option
def spec_list(table: str, as_json: bool, quiet: bool) -> None:
    """List a whole table."""
    rows: Any = {"faps": S.faps, "fps": S.feature_points, "visemes": S.visemes, "expressions": S.expressions,
            "groups": S.fap_groups}[table]()
    if as_json:
        echo_json([_row(r) for r in rows])
        return
    for r in rows:
        if table == "faps":
            click.echo(f"{r.id:3d}  {r.name:24s} {r.units:5s} {'U' if r.unidirectional else 'B'}  "
                       f"{r.positive_motion or '-':15s} group {r.group:2d}  FP {r.fdp_point or '-'}")
        elif table == "fps":
            click.echo(f"{r.fdp_index:3d}  {r.label:5s} {r.description}")
        elif table == "visemes":
            click.echo(f"{r.number:3d}  {r.label:4s} {' '.join(r.phonemes)}")
        elif table == "expressions":
            click.echo(f"{r.number:3d}  {r.name}")
        else:
            click.echo(f"{r.number:3d}  {r.name:28s} FAPs {r.fap_ids[0]}-{r.fap_ids[-1]}")
