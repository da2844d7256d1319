"""Running a batch: plan (what is done already), run the rest on an engine, record every item in the
manifest as it finishes, write the reports.

>>> from mpeg4fa.batch import run_batch                                     # doctest: +SKIP
>>> r = run_batch("convert", ["corpus/*.fap"], "out", engine="local")         # doctest: +SKIP
>>> r.done, r.failed                                                        # doctest: +SKIP
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ValidationError
from .engines import DaskEngine, LocalEngine, SerialEngine
from .inputs import expand, make_items
from .manifest import Manifest, is_done
from .tasks import get_task
from .worker import sha256_file


@dataclass
class BatchResult:
    """What a batch did.  ``total`` items in the inputs: ``done`` (now done, ``skipped`` of them already
    done before this run), ``failed`` (``failed_skipped`` of them failed before and were not retried),
    ``left`` (not run: interrupted).  ``records``: this run's item records.  ``seconds``: wall time of the
    run (engine start and warm-up included), ``engine_seconds``: from the first submission to the last
    result."""

    task: str
    out_dir: str
    engine: str
    workers: int
    total: int = 0
    done: int = 0
    skipped: int = 0
    failed: int = 0
    failed_skipped: int = 0
    left: int = 0
    interrupted: bool = False
    seconds: float = 0.0
    engine_seconds: float = 0.0
    records: list[dict[str, Any]] = field(default_factory=list)
    reports: dict[str, str] = field(default_factory=dict)

    def summary(self) -> str:
        """The one summary line the CLI prints."""
        rate = f", {len(self.records) / self.engine_seconds:.1f} items/s" if self.engine_seconds > 0 and \
            self.records else ""
        head = f"batch {self.task}: {self.total} item{'' if self.total == 1 else 's'}: {self.done} done"
        if self.skipped:
            head += f" ({self.skipped} already)"
        head += f", {self.failed} failed"
        if self.failed_skipped:
            head += f" ({self.failed_skipped} from before; --retry-failed runs them again)"
        if self.left:
            head += f", {self.left} left (interrupted: run again to resume)"
        where = f"{self.engine}×{self.workers}"
        tail = f"; report {self.reports['html']}" if "html" in self.reports else ""
        return f"{head} in {self.seconds:.1f} s on {where}{rate}{tail}"

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("task", "out_dir", "engine", "workers", "total", "done", "skipped",
                                              "failed", "failed_skipped", "left", "interrupted", "seconds",
                                              "engine_seconds", "reports", "records")}


def clean_options(options: dict[str, Any] | None) -> dict[str, Any]:
    """Options as JSON-ready values (paths as strings, tuples as lists)."""
    out = {}
    for k, v in sorted((options or {}).items()):
        if isinstance(v, os.PathLike):
            v = os.fspath(v)
        elif isinstance(v, tuple):
            v = list(v)
        out[k] = v
    return out


def plan(task_name: str, inputs: list[str], out_dir: str | os.PathLike, options: dict[str, Any] | None = None,
         *, retry_failed: bool = False, timings: str | None = None,
         base: str | None = None) -> tuple[list[dict], list[dict], Manifest]:
    """(all items, items to run, the open manifest).  Raises for inputs that name nothing."""
    task = get_task(task_name)
    opts = clean_options(options)
    entries = expand(list(inputs))
    items = make_items(entries, task.output_suffix(opts), needs=task.needs, timings=timings, base=base)
    if not items:
        raise ValidationError("no input files", source=", ".join(inputs) or "INPUTS")
    manifest = Manifest(out_dir, task_name, opts)
    todo = []
    for item in items:
        try:
            item["input_sha256"] = sha256_file(item["path"])
        except OSError:
            item["input_sha256"] = None
        rec = manifest.records.get(item["id"])
        if is_done(rec, out_dir, item["input_sha256"], manifest.key):
            continue
        if (rec and rec.get("state") == "failed" and not retry_failed and rec.get("options_key") == manifest.key
                and rec.get("input_sha256") == item["input_sha256"]):
            continue
        todo.append(item)
    return items, todo, manifest


def make_engine(engine: str = "local", workers: int | None = None, scheduler: str | None = None):
    """An engine by name: ``serial``, ``local`` (processes) or ``dask`` (``scheduler`` None: LocalCluster)."""
    if scheduler:
        return DaskEngine(scheduler, workers)
    if engine == "serial":
        return SerialEngine()
    if engine == "local":
        return LocalEngine(workers)
    if engine == "dask":
        return DaskEngine(None, workers)
    raise ValidationError(f"unknown engine {engine!r} (serial, local, dask)")


def run_batch(task_name: str, inputs: list[str], out_dir: str | os.PathLike, options: dict[str, Any] | None = None,
              *, engine: Any = "local", workers: int | None = None, scheduler: str | None = None,
              retry_failed: bool = False, timings: str | None = None, base: str | None = None,
              report: bool = True,
              on_start: Callable[[int, int], None] | None = None,
              on_item: Callable[[dict[str, Any]], None] | None = None) -> BatchResult:
    """Run ``task_name`` over ``inputs`` (files, globs, manifests) into ``out_dir``; resume from its manifest.

    engine: ``"serial"``, ``"local"``, ``"dask"`` or an engine object.  base: the folder output names are
    relative to (default: the inputs' common folder).  on_start(total, to_run) is called
    before the first item, on_item(record) after each.  KeyboardInterrupt stops the batch after recording
    what finished (the reports are still written) and propagates, with the partial result on the exception
    as ``exc.batch_result``.
    """
    t0 = time.perf_counter()
    out_dir = str(out_dir)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    items, todo, manifest = plan(task_name, inputs, out_dir, options, retry_failed=retry_failed, timings=timings,
                                  base=base)
    eng = make_engine(engine, workers, scheduler) if isinstance(engine, str) or scheduler else engine
    res = BatchResult(task_name, out_dir, eng.name, getattr(eng, "workers", 1), total=len(items))
    opts = clean_options(options)
    by_id = {it["id"]: it for it in todo}
    seen: set[str] = set()
    try:
        with manifest:
            if on_start is not None:
                on_start(len(items), len(todo))
            if todo:
                if getattr(eng, "warm_in_driver", False):
                    get_task(task_name).warm_up(opts)   # forked workers inherit the model (and a bad one
                                                        # is one error here, not one per item)
                with eng:
                    res.workers = getattr(eng, "workers", res.workers)
                    if hasattr(eng, "warm"):
                        eng.warm(task_name, opts)
                    jobs = [(task_name, {k: v for k, v in it.items() if k != "input_sha256"}, out_dir, opts)
                            for it in todo]
                    t1 = time.perf_counter()
                    for rec in eng.run(jobs):
                        if rec["id"] in seen:  # an engine never gives one twice; guard the manifest anyway
                            continue
                        seen.add(rec["id"])
                        rec["input_sha256"] = by_id[rec["id"]]["input_sha256"]
                        manifest.append(rec)
                        res.records.append(rec)
                        if on_item is not None:
                            on_item(rec)
                    res.engine_seconds = time.perf_counter() - t1
    except KeyboardInterrupt as exc:
        res.interrupted = True
        _finish(res, items, manifest, out_dir, t0, report)
        exc.batch_result = res  # type: ignore[attr-defined]
        raise
    _finish(res, items, manifest, out_dir, t0, report)
    return res


def _finish(res: BatchResult, items: list[dict], manifest: Manifest, out_dir: str, t0: float,
            report: bool) -> None:
    new = {r["id"] for r in res.records}
    for it in items:
        rec = manifest.records.get(it["id"])
        state = rec.get("state") if rec else None
        current = rec is not None and rec.get("options_key") == manifest.key and \
            rec.get("input_sha256") == it.get("input_sha256")
        if state == "done" and current:
            res.done += 1
            res.skipped += it["id"] not in new
        elif state == "failed" and current:
            res.failed += 1
            res.failed_skipped += it["id"] not in new
        else:
            res.left += 1
    res.seconds = time.perf_counter() - t0
    if report:
        from .report import write_reports

        res.reports = write_reports(out_dir)
