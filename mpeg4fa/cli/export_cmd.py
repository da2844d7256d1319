"""``mpeg4fa formats``: list the export registry; plus the export options other commands (decode) reuse.

``export_options`` adds ``--format``, ``--bake``, ``--max-targets``, ``--usd-skel`` and ``--audio`` to a click
command; ``export_animation`` calls :func:`mpeg4fa.export.write` with them, a progress bar, and returns the
``--json`` summary (files with sizes).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ._common import InputPath, echo_json, json_option, progress, quiet_option


def export_options(f: Callable | None = None, *, with_format: bool = True) -> Callable:
    """Decorator adding the common export flags (``--bake``, ``--max-targets``, ``--usd-skel``, ``--audio``,
    ``--meters-per-unit`` and,
    unless ``with_format=False``, ``--format`` as ``format_``); names match ``mpeg4fa.export.write`` keywords.
    Use as ``@export_options`` or ``@export_options(with_format=False)``."""

    def deco(fn: Callable) -> Callable:
        fn = click.option("--meters-per-unit", "meters_per_unit", type=click.FloatRange(min=0, min_open=True),
                          help="Model unit in metres (0.001 for millimetre models): glTF root scale, USD "
                               "metersPerUnit.")(fn)
        fn = click.option("--audio", type=InputPath(path_type=Path),
                          help="WAV to record with the animation (glTF extras.audio, USD SpatialAudio).")(fn)
        fn = click.option("--usd-skel", "usd_skel", is_flag=True,
                          help="USD: UsdSkel blend shapes (one per table interval) instead of time-sampled "
                               "points.")(fn)
        fn = click.option("--max-targets", "max_targets", type=click.IntRange(min=0),
                          help="glTF: most morph targets per mesh (unused dropped, equal tracks merged, else "
                               "baked).")(fn)
        fn = click.option("--bake", is_flag=True,
                          help="glTF: per-frame morph targets (at most 2 active) instead of the exact FAP "
                               "form.")(fn)
        if with_format:
            fn = click.option("--format", "format_", metavar="NAME",
                              help="Export format (default: from the output suffix); see `mpeg4fa formats`.")(fn)
        return fn

    return deco(f) if f is not None else deco


def export_animation(animation: Any, output: Path, *, format_: str | None = None, bake: bool = False,
                     max_targets: int | None = None, usd_skel: bool = False, audio: Path | None = None,
                     meters_per_unit: float | None = None, show_progress: bool = True,
                     diagnostics: list | None = None) -> dict[str, Any]:
    """Write ``animation`` and return ``{"format", "files": [{"path", "bytes"}], "bytes"}``."""
    from ..export import format_for, write

    fmt = format_for(output, format_)

    def bar(items, total, description):
        return progress(items, total, description, enabled=show_progress)

    options: dict[str, Any] = {"bake": bake, "max_targets": max_targets, "usd_skel": usd_skel, "audio": audio,
                               "meters_per_unit": meters_per_unit}
    options = {k: v for k, v in options.items() if v not in (None, False)}   # writers refuse what they lack
    if diagnostics is not None and fmt.module == "mpeg4fa.export.gltf":
        options["diagnostics"] = diagnostics
    files = write(animation, output, format=fmt.name, progress=bar, **options)
    rows = [{"path": str(p), "bytes": p.stat().st_size} for p in files]
    return {"format": fmt.name, "files": rows, "bytes": sum(r["bytes"] for r in rows)}


def format_summary(summary: dict[str, Any]) -> str:
    """One line: ``wrote N file(s), X MB (format)``."""
    n = len(summary["files"])
    return f"wrote {n} file{'s' if n != 1 else ''}, {summary['bytes'] / 1e6:.2f} MB ({summary['format']})"


@click.command("formats")
@json_option
@quiet_option
def formats(as_json: bool, quiet: bool) -> None:
    """List the export formats (name, suffixes, description); `--format NAME` picks one."""
    from ..export import FORMATS

    rows: list[dict[str, Any]] = [{"name": f.name, "suffixes": list(f.suffixes), "sequence": f.sequence, "module": f.module,
             "description": f.description} for f in FORMATS.values()]
    if as_json:
        echo_json(rows)
        return
    width = max(len(r["name"]) for r in rows)
    sw = max(len(" ".join(r["suffixes"]) or "(folder)") for r in rows)
    for r in rows:
        suffixes = " ".join(r["suffixes"]) or "(folder)"
        click.echo(f"{r['name'].ljust(width)}  {suffixes.ljust(sw)}  {r['description']}")
