"""``mpeg4fa batch TASK INPUTS... --out DIR [options of that command]``: run decode, render, quality,
convert or validate over a corpus, in local processes or on Dask, resumable, with one report (docs/batch.md).

The sub-commands are made from :data:`mpeg4fa.batch.TASKS`; each takes over the click options of the command
it runs, so adding a task to that table adds its sub-command.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import click

from ._common import GrammarOption, InputPath, OutputPath, console, echo_json


def render_extra() -> list[click.Parameter]:
    """Batch-only options of ``batch render``."""
    return [GrammarOption(["--format", "format"], role="format", type=click.Choice(["mp4", "png"]), default="mp4",
                         show_default=True, help="Output per stream: an MP4 video or one PNG frame.")]


def quality_extra() -> list[click.Parameter]:
    """Batch-only options of ``batch quality``."""
    return [click.Option(["--timings", "timings"], default=None, metavar="PATTERN",
                         help="Timing file per stream, e.g. 'timings/{stem}.json' ({stem}, {name}, {dir}); "
                              "default: a manifest's 'timings' column, else a sibling .json/.pho/.TextGrid/.lab "
                              "with the stream's stem.")]


def validate_extra() -> list[click.Parameter]:
    """Batch-only options of ``batch validate``."""
    return [GrammarOption(["-m", "--model", "scene"], role="model", type=InputPath(), default=None,
                         help="Face scene the streams are checked against (default: the default model); "
                              "scene inputs (.wrl/.bt) are validated themselves.")]


_COMMON_OPTIONS = ("out", "base", "dask", "scheduler", "workers", "serial", "retry_failed", "as_json", "quiet",
                   "show_progress")


def _common_params() -> list[click.Parameter]:
    return [
        click.Argument(["inputs"], nargs=-1, required=True),
        GrammarOption(["-o", "--output", "--out", "out"], role="output", required=True,
                      type=OutputPath(file_okay=False), metavar="DIR",
                      help="Batch folder: outputs (same names as the inputs), manifest, reports."),
        click.Option(["--base", "base"], default=None, metavar="DIR",
                     help="Name outputs relative to this folder (default: the inputs' common folder); "
                          "use the same for every task run into one batch folder."),
        click.Option(["--dask", "dask"], type=click.Choice(["local"]), default=None,
                     help="Run on a dask.distributed LocalCluster started for this batch."),
        click.Option(["--scheduler", "scheduler"], default=None, metavar="tcp://HOST:PORT",
                     help="Run on an existing Dask cluster (workers see the same paths)."),
        click.Option(["-j", "--workers", "workers"], type=click.IntRange(1), default=None,
                     help="Worker processes (default: the cores)."),
        click.Option(["--serial", "serial"], is_flag=True, help="Run every item in this process."),
        click.Option(["--retry-failed", "retry_failed"], is_flag=True,
                     help="Run the items that failed before again (done items are always skipped)."),
        GrammarOption(["--json", "as_json"], role="json", is_flag=True,
                      help="Print the result (summary and records) as JSON."),
        GrammarOption(["-q", "--quiet", "quiet"], role="quiet", is_flag=True,
                      help="No progress bar, no per-item errors."),
        GrammarOption(["--progress/--no-progress", "show_progress"], role="progress", default=True,
                      help="Progress bar on stderr (a terminal only)."),
    ]


def _task_params(task) -> list[click.Parameter]:
    params: list[click.Parameter] = []
    if task.cli is not None:
        module, attr, names = task.cli
        cmd = getattr(importlib.import_module(module), attr)
        by_name = {p.name: p for p in cmd.params}
        params += [by_name[n] for n in names]
    if task.extra_cli is not None:
        module, attr = task.extra_cli
        params += getattr(importlib.import_module(module), attr)()
    return params


def _check(task: str, opts: dict[str, Any]) -> None:
    """Usage errors found before any item runs (what the single command refuses up front)."""
    if task == "render":
        if opts.get("format", "mp4") == "mp4":
            if int(opts.get("size") or 512) % 2:
                raise click.BadParameter(f"{opts['size']} is odd: H.264 needs an even size", param_hint="--size")
            if opts.get("frame_number") is not None:
                raise click.BadParameter("--frame needs --format png", param_hint="--frame")
    if task == "decode":
        from ..export import format_for

        format_for("x." + (opts.get("fmt") or "npz"), opts.get("fmt"))


class _Bar:
    """The rich progress bar (items, rate, ETA) and the per-item error lines on stderr."""

    def __init__(self, task: str, enabled: bool, quiet: bool) -> None:
        self.task, self.quiet = task, quiet
        self.enabled = enabled and not quiet and sys.stderr.isatty()
        self.progress: Any = None   # a rich Progress while shown
        self.failed = 0

    def __enter__(self) -> _Bar:
        if self.enabled:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TaskProgressColumn, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self.progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                     TaskProgressColumn(), TextColumn("{task.fields[rate]}"),
                                     TextColumn("{task.fields[failed]}"), TimeElapsedColumn(), TextColumn("ETA"),
                                     TimeRemainingColumn(), console=console(stderr=True), transient=True)
            self.progress.__enter__()
        return self

    def start(self, total: int, todo: int) -> None:
        if self.progress is not None:
            self.bar = self.progress.add_task(f"batch {self.task}", total=todo, rate="", failed="")

    def item(self, rec: dict[str, Any]) -> None:
        if rec["state"] == "failed":
            self.failed += 1
            if not self.quiet:
                line = rec["error"] or f"{rec['input']}: error: failed"
                if self.progress is not None:
                    self.progress.console.print(line, markup=False, highlight=False)
                else:
                    click.echo(line, err=True)
        if self.progress is not None:
            self.progress.advance(self.bar)
            t = self.progress.tasks[0]
            speed = t.speed
            self.progress.update(self.bar, rate=f"{speed:.1f} items/s" if speed else "",
                                 failed=f"{self.failed} failed" if self.failed else "")

    def __exit__(self, *exc: Any) -> None:
        if self.progress is not None:
            self.progress.__exit__(*exc)


def _run(task_name: str, **kw: Any) -> None:
    from ..batch import run_batch

    common = {k: kw.pop(k) for k in _COMMON_OPTIONS}
    inputs = list(kw.pop("inputs"))
    timings = kw.pop("timings", None) if task_name == "quality" else None
    _check(task_name, kw)
    if common["dask"] and common["scheduler"]:
        raise click.UsageError("give --dask local or --scheduler, not both")
    engine = "serial" if common["serial"] else ("dask" if common["dask"] else "local")
    bar = _Bar(task_name, common["show_progress"], common["quiet"])
    try:
        with bar:
            res = run_batch(task_name, inputs, common["out"], kw, engine=engine, workers=common["workers"],
                            scheduler=common["scheduler"], retry_failed=common["retry_failed"], timings=timings,
                            base=common["base"],
                            on_start=bar.start, on_item=bar.item)
    except KeyboardInterrupt as exc:
        partial = getattr(exc, "batch_result", None)
        if partial is not None:
            click.echo(partial.summary(), err=True)
        click.echo("interrupted: the manifest keeps every finished item; run the same command to resume",
                   err=True)
        raise click.exceptions.Exit(130) from None
    if common["as_json"]:
        echo_json(res.as_dict())
    if not common["quiet"]:
        click.echo(res.summary(), err=True)
    if res.failed:
        raise click.exceptions.Exit(1)


def _make_command(task) -> click.Command:
    def callback(**kw: Any) -> None:
        _run(task.name, **kw)

    return click.Command(task.name, params=_common_params() + _task_params(task), callback=callback,
                         help=f"{task.help}\n\nINPUTS: files, glob patterns (quote them; ** recurses), folders "
                              f"(their .fap files) or manifests (.csv / .jsonl with a 'path' column).  Exit "
                              f"status: 0 all done, 1 some items failed, 2 bad usage, 130 interrupted.",
                         context_settings={"help_option_names": ["-h", "--help"]})


class _TaskGroup(click.Group):
    """Sub-commands made from the task table when asked for."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        from ..batch import TASKS

        return sorted(TASKS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        from ..batch import TASKS

        task = TASKS.get(name)
        return _make_command(task) if task is not None else None


@click.group("batch", cls=_TaskGroup)
def batch() -> None:
    """Run a command over a corpus of FAP streams: local processes (default) or Dask; resumable; one report
    (DIR/report.html, report.json, report.csv)."""
