"""The batch state manifest: ``DIR/batch-<task>.jsonl``, one JSON object per line, appended and flushed as
each item finishes, so that an interrupted batch (Ctrl-C, a killed driver, a power cut) keeps everything
finished so far.

The first line is a header ``{"kind": "mpeg4fa-batch", "version": 1, "task": ...}``; every later line is an
item record (see :func:`mpeg4fa.batch.worker.run_item`) plus ``input_sha256`` and ``options_key``.  The
last record of an item wins.  A last line cut short by an interruption is ignored when reading.

An item is *done* when its last record says ``done``, its input still has the recorded checksum, the options
are the same (``options_key``) and every output file is there with its recorded size.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any

from ..errors import ExportError

VERSION = 1


def manifest_path(out_dir: str | os.PathLike, task: str) -> Path:
    """``out_dir/batch-<task>.jsonl``."""
    return Path(out_dir) / f"batch-{task}.jsonl"


def options_key(task: str, options: dict[str, Any]) -> str:
    """A short checksum of the task and its options (an item redone with other options is not 'done')."""
    text = json.dumps({"task": task, "options": options}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def read_records(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """id -> last record in a manifest (empty when the file does not exist)."""
    p = Path(path)
    if not p.is_file():
        return {}
    out: dict[str, dict[str, Any]] = {}
    with open(p, encoding="utf-8") as f:
        for line in f:
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by an interruption
            if isinstance(rec, dict) and "id" in rec and "state" in rec:
                out[rec["id"]] = rec
    return out


def is_done(rec: dict[str, Any] | None, out_dir: str | os.PathLike, input_sha: str | None, key: str) -> bool:
    """True when ``rec`` says done for this input checksum and options, and its outputs are in place."""
    if not rec or rec.get("state") != "done" or rec.get("options_key") != key:
        return False
    if input_sha is None or rec.get("input_sha256") != input_sha:
        return False
    for o in rec.get("outputs", []):
        p = Path(out_dir) / o["path"]
        try:
            if p.stat().st_size != o["bytes"]:
                return False
        except OSError:
            return False
    return True


class Manifest:
    """Appends item records to ``DIR/batch-<task>.jsonl`` (one line each, flushed and fsync'ed)."""

    def __init__(self, out_dir: str | os.PathLike, task: str, options: dict[str, Any]) -> None:
        self.path = manifest_path(out_dir, task)
        self.task = task
        self.key = options_key(task, options)
        self.records = read_records(self.path)
        try:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
            new = not self.path.exists() or self.path.stat().st_size == 0
            self._f = open(self.path, "a", encoding="utf-8", newline="\n")
            if not new:
                self._terminate_last_line()
            else:
                self._write({"kind": "mpeg4fa-batch", "version": VERSION, "task": task,
                             "options": options}, default=str)
        except OSError as exc:
            raise ExportError(f"{self.path}: cannot write: {exc.strerror or exc}") from None

    def _terminate_last_line(self) -> None:
        """After an interruption the file may end inside a line: start the next record on its own line."""
        with open(self.path, "rb") as f:
            f.seek(-1, os.SEEK_END)
            last = f.read(1)
        if last != b"\n":
            self._f.write("\n")

    def _write(self, obj: dict[str, Any], default=None) -> None:
        self._f.write(json.dumps(obj, ensure_ascii=False, default=default, allow_nan=False) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def append(self, rec: dict[str, Any]) -> None:
        """Record one finished item (done or failed)."""
        rec = dict(rec, options_key=self.key)
        try:
            self._write(_clean(rec))
        except OSError as exc:
            raise ExportError(f"{self.path}: cannot write: {exc.strerror or exc}") from None
        self.records[rec["id"]] = rec

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> Manifest:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _clean(o: Any) -> Any:
    """JSON-safe copy: non-finite floats become None."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o
