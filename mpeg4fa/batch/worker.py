"""What runs in a worker process for one item: :func:`run_item` calls the task's item function and returns the
item's record (never raises for a bad input: the item fails with its positioned error message)."""

from __future__ import annotations

import hashlib
import os
import signal
import socket
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from ..errors import Mpeg4faError, ParseError, ValidationError


def sha256_file(path: str | os.PathLike, bufsize: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while True:
            buf = f.read(bufsize)
            if not buf:
                break
            h.update(buf)
    return h.hexdigest()


def error_line(exc: BaseException) -> str:
    """One line ``PATH[:line:col]: error: message`` for an mpeg4fa error (what the CLI prints), or
    ``error: internal: Type: message`` for anything else (a bug, reported in the item, not raised)."""
    if isinstance(exc, ParseError):
        return f"{exc.location()}: error: {exc.msg}"
    if isinstance(exc, Mpeg4faError):
        loc = exc.location()
        msg = getattr(exc, "msg", None) or exc.message
        return f"{loc}: error: {msg}" if loc else f"error: {msg}"
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: error: {exc.strerror or exc}"
    return f"error: internal: {type(exc).__name__}: {exc}"


def _rss_mb() -> float:
    """Peak resident memory of this process, MiB (Linux ru_maxrss is in KiB)."""
    import resource

    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)


def init_worker() -> None:
    """Process-pool initializer: Ctrl-C is the driver's business (it stops the batch and keeps the
    manifest); workers finish or are stopped by it.  The decode kernel runs one thread per worker (the
    engine already runs one worker per core), unless MPEG4FA_THREADS says otherwise."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    os.environ.setdefault("MPEG4FA_THREADS", "1")   # one process per core: no decode threads on top


def warm_worker(task_name: str, options: dict[str, Any]) -> int:
    """Run the task's warm-up in this (worker) process; returns the pid (for ``Client.run``)."""
    from .tasks import get_task

    get_task(task_name).warm_up(options)
    return os.getpid()


def run_item(task_name: str, item: dict[str, Any], out_dir: str, options: dict[str, Any]) -> dict[str, Any]:
    """Run one item of ``task_name``; return its record.

    Record keys: ``id``, ``input``, ``state`` (``done`` / ``failed``), ``outputs`` ([{path (relative to
    out_dir), sha256, bytes}]), ``figures``, ``error`` (one positioned line, or None), ``seconds`` (time of the
    task's item function in the worker; checksums and the rest are the batch's overhead), ``worker`` (host:pid),
    ``rss_mb`` (the worker's peak memory)."""
    from .tasks import get_task

    t0 = time.perf_counter()
    rec: dict[str, Any] = {"id": item["id"], "input": item["path"], "task": task_name, "state": "failed",
                           "outputs": [], "figures": {}, "error": None}
    try:
        task = get_task(task_name)
        out = Path(out_dir) / item["output"]
        if out.resolve() == Path(item["path"]).resolve():
            raise ValidationError("the output would overwrite the input", source=item["path"])
        out.parent.mkdir(parents=True, exist_ok=True)
        fn = task.function()
        t1 = time.perf_counter()
        figures = fn(item, out, options)
        rec["seconds"] = round(time.perf_counter() - t1, 6)
        files = figures.pop("files", None) or [out]
        rec["outputs"] = [{"path": Path(os.path.relpath(p, out_dir)).as_posix(), "sha256": sha256_file(p),
                           "bytes": os.path.getsize(p)} for p in files]
        rec["figures"] = figures
        rec["state"] = "done"
    except Exception as exc:  # noqa: BLE001 - an item never stops the batch
        rec["error"] = error_line(exc)
        if not isinstance(exc, (Mpeg4faError, OSError)):
            rec["traceback"] = traceback.format_exc(limit=8)
    rec.setdefault("seconds", round(time.perf_counter() - t0, 6))
    rec["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    rec["rss_mb"] = _rss_mb()
    sys.stdout.flush()
    return rec


def run_items(jobs: list[tuple]) -> list[dict[str, Any]]:
    """:func:`run_item` for several jobs in one call (one Dask task for a few items: the scheduler's
    per-task cost is paid once per chunk)."""
    return [run_item(*job) for job in jobs]
