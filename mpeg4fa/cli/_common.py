"""Small helpers shared by the CLI commands: JSON output, the rich console, progress bars."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

import click

from .._io import json_default

T = TypeVar("T")

json_option = click.option("--json", "as_json", is_flag=True, help="Print machine-readable JSON.")


_default = json_default


def echo_json(data: Any) -> None:
    click.echo(json.dumps(data, indent=2, default=_default, ensure_ascii=False))


def console(stderr: bool = False):
    from rich.console import Console

    return Console(stderr=stderr, highlight=False, soft_wrap=True)


def progress(items: Iterable[T], total: int | None, description: str, enabled: bool = True) -> Iterator[T]:
    """Iterate with a rich progress bar on stderr (off when ``enabled`` is False or stderr is no terminal and
    the work is short)."""
    if not enabled:
        yield from items
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=console(stderr=True), transient=True, disable=not sys.stderr.isatty()) as bar:
        task = bar.add_task(description, total=total)
        for item in items:
            yield item
            bar.advance(task)


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 error"``, ``"2 errors"`` (``many``: an irregular plural)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


class InputPath(click.ParamType):
    """An input file (or folder) checked the same way by every command: a missing, unreadable or wrong-kind
    path is ``PATH: error: cannot read: ...`` (exit 2), not a click usage message."""

    name = "path"

    def __init__(self, folder: bool = False) -> None:
        self.folder = folder

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> str:
        import os

        from ..errors import ValidationError

        path = os.fspath(value)
        if not os.path.exists(path):
            raise ValidationError("cannot read: No such file or directory", source=path)
        if self.folder and not os.path.isdir(path):
            raise ValidationError("cannot read: not a folder", source=path)
        if not self.folder and os.path.isdir(path):
            raise ValidationError("cannot read: is a folder, expected a file", source=path)
        if not os.access(path, os.R_OK):
            raise ValidationError("cannot read: Permission denied", source=path)
        return path


def decimals_option(f):
    """``--decimals N``: decimal places of the FAP values a generating command writes (default 0: integers,
    as the standard's FAP values are); ``--decimals exact`` keeps the engine's float32 values."""
    def convert(ctx, param, value):
        if value is None or value == "exact":
            return None if value == "exact" else 0
        try:
            n = int(value)
        except ValueError:
            raise click.BadParameter(f"{value!r} is not an integer 0..8 or 'exact'") from None
        if not 0 <= n <= 8:
            raise click.BadParameter(f"{n} is not in 0..8")
        return n

    return click.option("--decimals", default="0", show_default=True, callback=convert, metavar="N|exact",
                        help="Decimal places of the written FAP values (0: integers, as the standard's FAP "
                        "values are; 'exact': the engine's values).")(f)


def finish_stream(stream, decimals):
    """The stream a generating command writes and shows: rounded to ``decimals`` (None: unchanged)."""
    return stream if decimals is None else stream.rounded(decimals)
