"""The batch tasks: one :class:`Task` per command that ``mpeg4fa batch`` can run over a corpus.

The registry :data:`TASKS` is the one table of tasks; :func:`register_task` adds one (``retarget`` is added
this way by its own module).  A task names

- ``run``: ``"module:function"`` called in a worker as ``function(item, out_path, options) -> dict`` (the
  item's figures); it writes its output(s) atomically at ``out_path`` and returns the figures, or raises an
  :class:`~mpeg4fa.errors.Mpeg4faError` (the item fails with that error's positioned message);
- ``suffix``: how an input's name becomes the output's name (``options -> suffix``);
- ``cli``: the ``(module, command, parameter names)`` whose click options ``mpeg4fa batch TASK`` takes over,
  so a batch task has exactly the options of the command it runs (the library never imports click).

Per-process cache: :func:`cached` keeps face models, parsed scenes and calibrations for the life of a worker
process, so their start-up is paid once per worker and not once per item.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .. import options as _options
from ..errors import ValidationError


@dataclass(frozen=True)
class Task:
    """One batch task.

    name: the sub-command name.  run: ``"module:function"`` (see module docstring).  suffix: output suffix,
    a string or ``options -> str`` (e.g. ``".npz"``; ``".quality.json"``).  needs: per-item fields the task
    reads beyond the input path (``"timings"``, ``"audio"``).  cli: ``(module, command attribute,
    (parameter names...))`` of the click command whose options the batch sub-command copies.  extra_cli:
    ``(module, attribute)`` of a callable returning more click parameters (batch-only options).
    help: one line for ``mpeg4fa batch --help``.  warm: ``"module:function"`` loading in the driver what
    the items need (imports, the face model) before local workers are forked from it.
    """

    name: str
    run: str
    suffix: str | Callable[[dict[str, Any]], str]
    help: str
    cli: tuple[str, str, tuple[str, ...]] | None = None
    extra_cli: tuple[str, str] | None = None
    needs: tuple[str, ...] = ()
    warm: str | None = None

    def warm_up(self, options: dict[str, Any]) -> None:
        """Run the task's warm-up (``"module:function"`` called as ``function(name, options)``), if any."""
        if self.warm:
            module, _, attr = self.warm.partition(":")
            getattr(importlib.import_module(module), attr)(self.name, options)

    def output_suffix(self, options: dict[str, Any]) -> str:
        """The suffix that replaces the input's last suffix in the output name."""
        return self.suffix(options) if callable(self.suffix) else self.suffix

    def function(self) -> Callable[..., dict[str, Any]]:
        """The item function (imported on first use, in the worker)."""
        module, _, attr = self.run.partition(":")
        return getattr(importlib.import_module(module), attr)


#: task name -> Task.  The one table of batch tasks (``register_task`` adds to it).
TASKS: dict[str, Task] = {}


def register_task(task: Task) -> None:
    """Add (or replace) a batch task in :data:`TASKS`."""
    TASKS[task.name] = task


def get_task(name: str) -> Task:
    """The task called ``name``; :class:`ValidationError` for an unknown name."""
    try:
        return TASKS[name]
    except KeyError:
        raise ValidationError(f"unknown batch task {name!r} (known: {', '.join(sorted(TASKS))})") from None


# ---- per-process cache -------------------------------------------------------------------------------------

_CACHE: dict[tuple, Any] = {}


def cached(key: tuple, factory: Callable[[], Any]) -> Any:
    """``factory()`` computed once per process for ``key`` (models, scenes, calibrations)."""
    try:
        return _CACHE[key]
    except KeyError:
        value = _CACHE[key] = factory()
        return value


def cache_keys() -> list[tuple]:
    """The keys cached in this process (for tests and the benchmark)."""
    return list(_CACHE)


# ---- the built-in tasks ------------------------------------------------------------------------------------

_ITEMS = "mpeg4fa.batch.items"
_WARM = f"{_ITEMS}:warm"

#: the decoder options (the one table, :data:`mpeg4fa.options.OPTIONS`): what decode and render take over
_DECODER = _options.names()
_DECODE_OPTS = ("model_path", "fmt", *_DECODER, "chunk", "no_exact", "bake", "max_targets", "usd_skel",
                "meters_per_unit")


def _decode_suffix(options: dict[str, Any]) -> str:
    return "." + str(options.get("fmt") or "npz").lower()


def _render_suffix(options: dict[str, Any]) -> str:
    return "." + str(options.get("format") or "mp4").lower()


register_task(Task(
    "decode", f"{_ITEMS}:decode_item", _decode_suffix, "Decode FAP streams on a face model to meshes.",
    cli=("mpeg4fa.cli.decode_cmd", "decode", _DECODE_OPTS), needs=("audio",), warm=_WARM))
register_task(Task(
    "render", f"{_ITEMS}:render_item", _render_suffix, "Render FAP streams to MP4 videos (or PNG frames).",
    cli=("mpeg4fa.cli.render_cmd", "render", ("model", *_DECODER, "size", "view", "fps", "frame_number",
                                              "overlay", "aa")),
    extra_cli=("mpeg4fa.cli.batch_cmd", "render_extra"), needs=("audio",), warm=_WARM))
register_task(Task(
    "quality", f"{_ITEMS}:quality_item", ".quality.json", "Lip-sync quality measures of FAP streams.",
    cli=("mpeg4fa.cli.speech_cmd", "quality", ("lang", "fmt", "alphabet", "tier", "closure_bound",
                                               "mesh_model", "model_path",
                                               *_options.names("scene", "model", "stream"))),
    extra_cli=("mpeg4fa.cli.batch_cmd", "quality_extra"), needs=("timings",), warm=_WARM))
register_task(Task(
    "convert", f"{_ITEMS}:convert_item", ".fap", "Rewrite FAP streams as canonical version 2.1 (fap convert).",
    cli=("mpeg4fa.cli.fap_cmd", "convert", (*_options.names("stream"), "strict")),
    warm=_WARM))
register_task(Task(
    "validate", f"{_ITEMS}:validate_item", ".validate.json",
    "Check FAP streams against a face model (or face scenes).",
    cli=("mpeg4fa.cli.validate_cmd", "validate", ("select", "ignore", "no_motion", "face", "strict_bifs",
                                                  *_options.names("stream"))),
    extra_cli=("mpeg4fa.cli.batch_cmd", "validate_extra"), warm=_WARM))


def _retarget_suffix(options: dict[str, Any]) -> str:
    from ..rigs.retarget import output_suffix

    return output_suffix(options.get("to"), options.get("from_"), options.get("onto"), options.get("fmt"))


register_task(Task(
    "retarget", f"{_ITEMS}:retarget_item", _retarget_suffix,
    "Retarget FAP streams to ARKit, Oculus visemes or Rhubarb cues (or rig files to FAP streams).",
    cli=("mpeg4fa.cli.retarget_cmd", "retarget", ("to", "from_", "onto", "map_file", "fmt", "viseme_format",
                                                  "fps", "capture_fps", "highlevel", *_options.names("stream")))))
