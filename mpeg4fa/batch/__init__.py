"""Corpus-scale runs: decode, render, score, convert and validate thousands of FAP streams with one report,
in local worker processes or on a Dask cluster (``mpeg4fa batch``, docs/batch.md).

- :func:`run_batch` (``runner``): plan what is left, run it on an engine, keep the manifest, write reports;
- :data:`TASKS` / :func:`register_task` / :class:`Task` (``tasks``): the one table of batch tasks;
- :class:`SerialEngine`, :class:`LocalEngine`, :class:`DaskEngine` (``engines``);
- :func:`write_reports` (``report``): report.json / report.csv / report.html from a batch folder;
- :func:`read_records` (``manifest``): the state of each item in ``DIR/batch-<task>.jsonl``.

Every item's output is what the single-file command writes, byte for byte, on every engine.
"""

from __future__ import annotations

from .engines import DaskEngine, LocalEngine, SerialEngine, cpu_count
from .manifest import manifest_path, read_records
from .report import write_reports
from .runner import BatchResult, make_engine, plan, run_batch
from .tasks import TASKS, Task, get_task, register_task
from .worker import run_item, sha256_file

__all__ = ["run_batch", "plan", "make_engine", "BatchResult", "TASKS", "Task", "register_task", "get_task",
           "SerialEngine", "LocalEngine", "DaskEngine", "cpu_count", "write_reports", "read_records",
           "manifest_path", "run_item", "sha256_file"]
