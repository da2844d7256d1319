"""Batch inputs: files, glob patterns and manifests (CSV or JSON lines) -> a list of items.

An item is a dict: ``id`` (the input's path relative to the inputs' common folder, POSIX form; the report's
row key), ``path`` (as given, or joined to its manifest's folder), ``output`` (the output's path relative to
the batch folder: ``id`` with the task's suffix), and the optional per-item fields ``timings`` and ``audio``.

Manifest rows (CSV with a header row, or one JSON object per line) name the input in ``path`` (or
``input``) and may give ``output``, ``timings``, ``audio`` and ``id``; relative paths are relative to the
manifest's folder.  Lines that are empty or start with ``#`` are skipped in JSON lines.
"""

from __future__ import annotations

import csv
import glob
import json
import os
from pathlib import Path
from typing import Any

from ..errors import ParseError, ValidationError

MANIFEST_SUFFIXES = (".csv", ".jsonl", ".ndjson")
FIELDS = ("path", "input", "output", "timings", "audio", "id")
TIMING_SUFFIXES = (".json", ".pho", ".TextGrid", ".textgrid", ".lab")


def _is_glob(text: str) -> bool:
    return any(c in text for c in "*?[")


def _rows_csv(path: Path) -> list[tuple[int, dict[str, str]]]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParseError(f"cannot read manifest: {getattr(exc, 'strerror', None) or exc}", source=str(path)) from None
    reader = csv.DictReader(text.splitlines())
    if not reader.fieldnames or not ({"path", "input"} & {f.strip() for f in reader.fieldnames}):
        raise ParseError("manifest header needs a 'path' (or 'input') column", source=str(path), line=1, col=1)
    rows = []
    for k, row in enumerate(reader, start=2):
        rows.append((k, {(key or "").strip(): (val or "").strip() for key, val in row.items() if key}))
    return rows


def _rows_jsonl(path: Path) -> list[tuple[int, dict[str, Any]]]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParseError(f"cannot read manifest: {getattr(exc, 'strerror', None) or exc}", source=str(path)) from None
    rows = []
    for k, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ParseError(f"not JSON: {exc.msg}", source=str(path), line=k, col=exc.colno) from None
        if not isinstance(obj, dict):
            raise ParseError("a manifest line must be a JSON object", source=str(path), line=k, col=1)
        if "kind" in obj and "path" not in obj and "input" not in obj:
            continue  # a batch state manifest's header line
        rows.append((k, obj))
    return rows


def _from_manifest(path: Path) -> list[dict[str, Any]]:
    rows = _rows_csv(path) if path.suffix.lower() == ".csv" else _rows_jsonl(path)
    base = path.parent
    out = []
    for line, row in rows:
        src = row.get("path") or row.get("input")
        if not src or not isinstance(src, str):
            raise ParseError("row has no 'path'", source=str(path), line=line, col=1)
        entry: dict[str, Any] = {"path": _join(base, src)}
        for key in ("timings", "audio"):
            if row.get(key):
                entry[key] = _join(base, str(row[key]))
        for key in ("output", "id"):
            if row.get(key):
                entry[key] = str(row[key])
        out.append(entry)
    return out


def _join(base: Path, p: str) -> str:
    return p if os.path.isabs(p) else os.path.normpath(str(base / p))


def expand(inputs: list[str], *, manifests: bool = True) -> list[dict[str, Any]]:
    """The raw entries (``path`` and optional fields) for INPUTS: files, globs (``**`` recurses) and
    manifests.  A glob that matches nothing is an error; a listed file that does not exist becomes an item
    that fails (its error names it)."""
    entries: list[dict[str, Any]] = []
    for text in inputs:
        p = Path(text)
        if manifests and p.suffix.lower() in MANIFEST_SUFFIXES and not _is_glob(text):
            entries.extend(_from_manifest(p))
        elif _is_glob(text):
            hits = sorted(h for h in glob.glob(text, recursive=True) if os.path.isfile(h))
            if not hits:
                raise ValidationError("the pattern matches no file", source=text)
            entries.extend({"path": h} for h in hits)
        elif p.is_dir():
            hits = sorted(str(h) for h in p.rglob("*.fap") if h.is_file())
            if not hits:
                raise ValidationError("the folder holds no .fap file", source=text)
            entries.extend({"path": h} for h in hits)
        else:
            entries.append({"path": text})
    return entries


def _sibling_timings(path: str, pattern: str | None) -> str | None:
    p = Path(path)
    if pattern:
        return pattern.replace("{stem}", p.stem).replace("{name}", p.name).replace("{dir}", str(p.parent))
    for suf in TIMING_SUFFIXES:
        sibling = p.with_suffix(suf)
        if sibling.is_file():
            return str(sibling)
    return None


def make_items(entries: list[dict[str, Any]], suffix: str, *, needs: tuple[str, ...] = (),
               timings: str | None = None, base: str | None = None) -> list[dict[str, Any]]:
    """Items from raw entries: duplicates (same resolved path) dropped, ids relative to the common folder,
    outputs named ``id`` with its last suffix replaced by ``suffix``.  Two items with one output name are an
    error.  ``base``: the folder ids and output names are relative to (default: the inputs' common folder;
    inputs outside it are an error).  ``timings``: a pattern with ``{stem}``/``{name}``/``{dir}`` for items
    without a timings field (else a sibling with a timing-file suffix is used)."""
    seen: set[str] = set()
    unique = []
    for e in entries:
        key = os.path.realpath(e["path"])
        if key in seen:
            continue
        seen.add(key)
        unique.append(e)
    if not unique:
        return []
    if base is not None:
        base = os.path.abspath(base)
        for e in unique:
            if os.path.commonpath([base, os.path.abspath(e["path"])]) != base:
                raise ValidationError(f"the input is not inside --base {base}", source=e["path"])
    else:
        parents = [os.path.dirname(os.path.abspath(e["path"])) for e in unique]
        try:
            base = os.path.commonpath(parents)
        except ValueError:  # different drives
            base = ""
    items: list[dict[str, Any]] = []
    outputs: dict[str, str] = {}
    for e in unique:
        rel = os.path.relpath(os.path.abspath(e["path"]), base) if base else os.path.basename(e["path"])
        ident = e.get("id") or Path(rel).as_posix()
        if e.get("output"):
            out = str(e["output"])
        elif Path(rel).suffix:
            out = Path(rel).with_suffix(suffix).as_posix()
        else:
            out = Path(rel).as_posix() + suffix
        if os.path.isabs(out) or ".." in Path(out).parts:
            raise ValidationError(f"output name {out!r} leaves the batch folder", source=e["path"])
        if out in outputs:
            raise ValidationError(f"two inputs would write {out} ({outputs[out]} and {e['path']})",
                                  source=e["path"])
        outputs[out] = e["path"]
        item = {"id": ident, "path": e["path"], "output": out}
        if "timings" in needs:
            t = e.get("timings") or _sibling_timings(e["path"], timings)
            if t:
                item["timings"] = t
        if "audio" in needs and e.get("audio"):
            item["audio"] = e["audio"]
        items.append(item)
    return items
