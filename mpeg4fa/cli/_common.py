"""Small helpers shared by the CLI commands: JSON output, the rich console, progress bars."""

from __future__ import annotations

import contextlib
import functools
import json
import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

import click

from .._io import json_default

T = TypeVar("T")

class GrammarOption(click.Option):
    """A click option made by one of the grammar helpers below (docs/cli.md); ``role`` names which, so the
    grammar test (tests/test_cli_grammar.py) can tell ``--format`` the output format from a hand-made one."""

    def __init__(self, *args: Any, role: str = "", **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.role = role


def _grammar(role: str, *decls: str, **kw: Any):
    return click.option(*decls, cls=GrammarOption, role=role, **kw)


json_option = _grammar("json", "--json", "as_json", is_flag=True, help="Print machine-readable JSON (stdout).")
quiet_option = _grammar("quiet", "-q", "--quiet", is_flag=True,
                        help="Do not print warnings, notes or progress on stderr (the result is still printed).")


def progress_option(f):
    """``--progress/--no-progress`` (``show_progress``): the progress bar on stderr (a terminal only)."""
    return _grammar("progress", "--progress/--no-progress", "show_progress", default=True,
                    help="Progress bar on stderr (shown on a terminal only).")(f)


@contextlib.contextmanager
def progress_bar(enabled: bool, description: str):
    """Yield a ``progress(done, total)`` callback drawing a rich bar on stderr (None when disabled)."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)

def model_option(help: str = "Face model scene (.wrl, .wrl.gz, .bt); default: the embedded default model.",
                 dest: str = "model_path", **kw: Any):
    """``-m/--model SCENE``: the face model, an input checked by :class:`InputPath`."""
    return _grammar("model", "-m", "--model", dest, type=InputPath(), default=None, help=help, **kw)


def output_option(help: str, *, dest: str = "output", required: bool = True, folder: bool = False, **kw: Any):
    """``-o/--output PATH``: what the command writes (a file, or a folder with ``folder=True``)."""
    ptype = OutputPath(file_okay=kw.pop("file_okay", not folder), dir_okay=kw.pop("dir_okay", folder),
                       path_type=kw.pop("path_type", None))
    return _grammar("output", "-o", "--output", dest, type=ptype, required=required, help=help, **kw)


def format_option(help: str, *, dest: str = "fmt", **kw: Any):
    """``--format NAME``: the OUTPUT format, and nothing else (input syntax is ``--scene-format`` & co)."""
    return _grammar("format", "--format", dest, help=help, **kw)


def lang_option(help: str = "Language: en, es (hand-written phoneme sets) or any espeak-ng language or voice "
                "(fr, de, ru, cmn, en-gb, es-419, ...).", default: str | None = "en", **kw: Any):
    """``--lang LANG``: the language, everywhere (``--voice`` is a deprecated alias where it existed)."""
    return _grammar("lang", "--lang", "lang", default=default, show_default=default is not None, help=help, **kw)


def deprecated_alias(old: str, new: str, *, flag: bool = False, metavar: str | None = None):
    """A hidden option ``old`` (e.g. ``--voice``) that still works: its value goes to parameter ``new``
    (unless that was given too) with ``warning: --voice is deprecated; use --lang`` on stderr."""
    dest = "deprecated_" + old.lstrip("-").replace("-", "_")

    def deco(f):
        @functools.wraps(f)
        def wrapper(*args: Any, **kw: Any) -> Any:
            value = kw.pop(dest)
            if value is not None and value is not False:
                ctx = click.get_current_context()
                param = next(p for p in ctx.command.params if p.name == new)
                click.echo(f"warning: {old} is deprecated; use {param.opts[-1]}", err=True)
                if ctx.get_parameter_source(new) in (None, click.core.ParameterSource.DEFAULT):
                    kw[new] = value
            return f(*args, **kw)

        return _grammar("deprecated", old, dest, hidden=True, default=None, is_flag=flag, metavar=metavar,
                        help=f"Deprecated alias of the parameter {new}.")(wrapper)

    return deco


def port_option(default: int = 8000, help: str = "TCP port (0: a free one)."):
    """``--port N`` (0..65535; 0: a free one) of the commands that serve or send."""
    return _grammar("port", "--port", "port", type=click.IntRange(0, 65535), default=default, show_default=True,
                    help=help)


def host_port_options(default_port: int = 8000):
    """``--host`` (default 127.0.0.1) and ``--port`` (0: a free one) of the commands that serve."""
    def deco(f):
        f = port_option(default_port)(f)
        return _grammar("host", "--host", "host", default="127.0.0.1", show_default=True,
                        help="Address to listen on (or send to).")(f)
    return deco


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

    def __init__(self, folder: bool = False, path_type: type | None = None) -> None:
        self.folder = folder
        self.path_type = path_type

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
        return self.path_type(path) if self.path_type is not None else path


class OutputPath(click.Path):
    """A path the command writes (a file, or a folder): click.Path, named so the grammar test can tell every
    path parameter is either an :class:`InputPath` or an output."""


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
