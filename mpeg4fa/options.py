"""The one table of decoder options (DECISIONS.md D1–D18): name, decision, values, default, help, CLI spelling.

Everything that names a decoder option reads it from :data:`OPTIONS`:

- the API checks its keywords with :func:`check_keywords` (an unknown keyword names the valid ones) and its
  values with :func:`check` (a bad value names the decision);
- the CLI applies the same click options to every command that decodes (``mpeg4fa.cli._decoding``);
- ``mpeg4fa.conformance`` turns case options into flags with :func:`to_cli`;
- the decisions table of docs/decoder.md is :func:`markdown_table` (``tools/options_table.py`` writes it, a
  test checks the page holds exactly that).

This module imports nothing heavy (only :mod:`mpeg4fa.errors`), so every layer may use it.

Each option acts in one or more **stages** of the pipeline:

- ``"scene"``: reading the scene file (``mpeg4fa.scene.load``; ``scene_format`` is its ``format``);
- ``"model"``: building the face model (``mpeg4fa.load_model`` / ``FaceModel.from_scene``);
- ``"stream"``: reading the FAP stream (``mpeg4fa.fba.streams.read_stream`` and the .fap / FBA readers);
- ``"decode"``: interpreting it (``mpeg4fa.decode`` / ``decode_iter``).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import ValidationError

STAGES = ("scene", "model", "stream", "decode")


class OptionError(ValidationError, TypeError):
    """An unknown option keyword (also a :class:`TypeError`, as Python's own unexpected-keyword error is)."""


@dataclass(frozen=True)
class Option:
    """One decoder option.

    name: the keyword (also the click parameter name).  decision: ``"D6"``, ``"D14.10"``, or ``""`` for an
    option no decision names (``backend``).  kind: ``"choice"`` (one of ``choices``), ``"bool"``,
    ``"number"`` (finite, > 0), ``"fapu"`` (None or a mapping of the five raw FAPU distances), ``"name"``
    (None or a DEF name) or ``"mirror"`` (False, True, "lr", "io").  default: the API default.  help: one
    line for ``--help`` and the docs.  cli: the flag.  stages: where the option acts (see the module).
    cli_values: CLI word -> API value where they differ (``--mirror off`` = ``mirror=False``).
    values_doc: the values column of the docs table (default first).
    """

    name: str
    decision: str
    kind: str
    default: Any
    help: str
    cli: str
    stages: tuple[str, ...]
    choices: tuple[Any, ...] = ()
    cli_values: Mapping[str, Any] = field(default_factory=dict)
    values_doc: str = ""

    @property
    def cli_default(self) -> Any:
        """The default as the CLI spells it."""
        for word, value in self.cli_values.items():
            if value is self.default or (type(value) is type(self.default) and value == self.default):
                return word
        return self.default

    def where(self) -> str:
        """``" (D6)"``: the decision cited in messages (empty for an option no decision names)."""
        return f" ({self.decision})" if self.decision else ""

    def check(self, value: Any) -> Any:
        """``value`` if this option accepts it, else :class:`ValidationError` naming the option and decision."""
        ok = True
        if self.kind == "choice":
            ok = isinstance(value, str) and value in self.choices
            if not ok:
                raise ValidationError(f"{self.name} must be one of {', '.join(map(repr, self.choices))}, not "
                                      f"{value!r}{self.where()}")
        elif self.kind == "mirror":
            ok = _in(value, (False, True, "lr", "io"))
            if not ok:
                raise ValidationError(f"mirror must be False, True, 'lr' or 'io', not {value!r}{self.where()}")
        elif self.kind == "bool":
            ok = _in(value, (False, True))
        elif self.kind == "number":
            ok = not isinstance(value, (bool, str, bytes)) and _positive(value)
            if not ok:
                raise ValidationError(f"{self.name} must be a finite number > 0, not {value!r}{self.where()}")
        elif self.kind == "fapu":
            ok = value is None or isinstance(value, Mapping)
        elif self.kind == "name":
            ok = value is None or isinstance(value, str)
        if not ok:
            allowed = self.values_doc.replace("\\|", "or").replace("`", "")
            raise ValidationError(f"{self.name} must be {allowed}, not {value!r}{self.where()}")
        return value

    def from_cli(self, value: Any) -> Any:
        """The API value of a CLI value (``"off"`` -> False; ``--fapu`` text -> mapping)."""
        if value is None:
            return self.default
        if self.cli_values and isinstance(value, str) and value in self.cli_values:
            return self.cli_values[value]
        if self.kind == "fapu" and isinstance(value, str):
            return parse_fapu_text(value)     # names and values are checked where the model takes them (D1)
        if self.kind == "number":
            return float(value)
        return value

    def to_cli(self, value: Any) -> list[str]:
        """The flags that give ``value`` (``[]`` for a false flag or None)."""
        if self.kind == "bool":
            return [self.cli] if value else []
        if value is None:
            return []
        for word, v in self.cli_values.items():
            if v is value or (type(v) is type(value) and v == value):
                return [self.cli, word]
        if self.kind == "fapu" and isinstance(value, Mapping):
            return [self.cli, ",".join(f"{k}={_num(v)}" for k, v in value.items())]
        if isinstance(value, (int, float)):
            return [self.cli, _num(value)]
        return [self.cli, str(value)]


def _in(value: Any, allowed: tuple) -> bool:
    """``value in allowed`` that never raises (an array or an odd type is simply not allowed)."""
    try:
        return bool(value in allowed)
    except (TypeError, ValueError):
        return False


def _positive(v: Any) -> bool:
    try:
        return math.isfinite(float(v)) and float(v) > 0
    except (TypeError, ValueError):
        return False


def _num(v: Any) -> str:
    return str(int(v)) if float(v).is_integer() else repr(float(v))


def _choice(name: str, decision: str, choices: tuple[str, ...], help: str, stages: tuple[str, ...]) -> Option:
    return Option(name, decision, "choice", choices[0], help, "--" + name.replace("_", "-"), stages, choices,
                  values_doc=" \\| ".join(f'`"{c}"`' for c in choices))


_TABLE: tuple[Option, ...] = (
    Option("fapu", "D1", "fapu", None,
           "Explicit FAPU distances in model units, e.g. ES0=69,IRISD0=16,ENS0=51,MNS0=30,MW0=50.", "--fapu",
           ("model",), values_doc="`None` \\| mapping of ES0, IRISD0, ENS0, MNS0, MW0 (model units)"),
    _choice("displacement_order", "D2", ("vertex", "interval"), "FaceDefMesh displacements layout.", ("model",)),
    _choice("beyond", "D3", ("extrapolate", "clamp"), "FAP values beyond the outer interval borders.",
            ("decode",)),
    _choice("table_units", "D3", ("fapu", "model"), "FaceDefMesh displacements per FAPU or per model unit.",
            ("decode",)),
    _choice("transform_units", "D4", ("fapu", "model"), "FaceDefTransform amplitude P×FAPU or P.", ("decode",)),
    _choice("highlevel_amplitude", "D5", ("raw", "unit"), "Viseme/expression amplitudes 0..63 or 0..1.",
            ("decode",)),
    _choice("unmasked", "D6", ("hold", "zero", "interpolate"), "Value of FAPs not transmitted in a frame.",
            ("decode",)),
    Option("mirror", "D7", "mirror", False,
           "Fill never-transmitted FAPs from their left/right (lr) and inner/outer (io) counterparts.", "--mirror",
           ("decode",), ("off", "on", "lr", "io"), {"off": False, "on": True, "lr": "lr", "io": "io"},
           values_doc='`False` \\| `True` \\| `"lr"` \\| `"io"` (CLI: off, on, lr, io)'),
    _choice("fit", "D8", ("ignore", "error"), "A Face with FIT: warn and ignore it, or refuse it.", ("model",)),
    _choice("scene_format", "D9", ("auto", "vrml", "bt"), "Scene file syntax (auto: the '#VRML V2.0 utf8' "
            "header, else BT).", ("scene", "model")),
    Option("face", "D9", "name", None, "DEF name of the Face node to use (default: the first Face).", "--face",
           ("model",), values_doc="`None` \\| DEF name"),
    _choice("range_check", "D10", ("default", "strict", "lenient"), "FAP value range checks: strict = outside "
            "the documented range is an error, lenient = beyond the bitstream limit is a warning.",
            ("stream", "decode")),
    Option("v20_divisor", "D14", "number", 1,
           "Divide the low-level values of version-2.0 .fap files (20 reproduces VREng).", "--v20-divisor",
           ("stream",), values_doc="`1` \\| positive number"),
    Option("lenient", "D14.10", "bool", False,
           "Recoverable input problems become warnings saying what was done (.fap: a truncated last record "
           "dropped, extra value tokens and a 69th mask token ignored).", "--lenient", ("stream",), values_doc="`False` \\| `True`"),
    _choice("alphabet_defaults", "D15", ("per_intra", "once"), "FBA bitstreams: default alphabets recomputed "
            "at every intra plane, or installed once (VIS-DEC).", ("stream",)),
    _choice("legacy_start_codes", "D15", ("accept", "refuse"), "FBA bitstreams: legacy start codes "
            "0x101/0x103 accepted with a warning, or refused.", ("stream",)),
    Option("strict_bifs", "D17, D18", "bool", False,
           "GPAC's BIFS: FAP/FDP field-name aliases refused (D17), nodes outside their BIFS node type are errors "
           "(D18).", "--strict-bifs", ("scene", "model", "decode"), values_doc="`False` \\| `True`"),
    Option("backend", "", "choice", "auto",
           "Batch geometry: the compiled kernel or numpy GEMMs, same results (auto: the faster of the two on "
           "this machine, measured once and cached; mpeg4fa bench --quick says which and why).", "--backend",
           ("decode",), ("auto", "kernel", "numpy"), values_doc='`"auto"` \\| `"kernel"` \\| `"numpy"`'),
)

def parse_fapu_text(text: str) -> dict[str, float]:
    """``ES0=69,IRISD0=16,ENS0=51,MNS0=30,MW0=50`` (CLI ``--fapu``, D1) -> {name: value}; the names and the
    values' ranges are checked by :func:`mpeg4fa.model.fapu.explicit_fapu` when a model takes them."""
    out: dict[str, float] = {}
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise ValidationError(f"--fapu item {item!r} is not NAME=VALUE (D1)")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise ValidationError(f"--fapu {k.strip()} = {v!r} is not a number (D1)") from None
    return out


#: option name -> :class:`Option`, in DECISIONS.md order.  The one table of decoder options.
OPTIONS: dict[str, Option] = {o.name: o for o in _TABLE}


def names(*stages: str) -> tuple[str, ...]:
    """The options acting in any of ``stages`` (all stages when none is given), in table order."""
    want = set(stages or STAGES)
    bad = want - set(STAGES)
    if bad:
        raise ValueError(f"unknown stage(s) {sorted(bad)}; stages: {', '.join(STAGES)}")
    return tuple(o.name for o in _TABLE if want & set(o.stages))


def defaults(*stages: str) -> dict[str, Any]:
    """``{name: default}`` of the options of ``stages``."""
    return {n: OPTIONS[n].default for n in names(*stages)}


def choices(name: str) -> tuple[Any, ...]:
    """The allowed values of a choice option (``choices("unmasked")`` -> ``("hold", "zero", "interpolate")``)."""
    return OPTIONS[name].choices


def check(name: str, value: Any) -> Any:
    """``value`` if option ``name`` accepts it, else :class:`ValidationError` naming the decision."""
    return OPTIONS[name].check(value)


def check_keywords(where: str, given: Iterable[str], valid: Iterable[str]) -> None:
    """Raise :class:`OptionError` for keywords in ``given`` that are not in ``valid``: the message names the
    function (``where``), the unknown keywords, a close match, and every valid keyword."""
    valid = list(valid)
    unknown = [k for k in given if k not in valid]
    if not unknown:
        return
    hints = []
    for k in unknown:
        close = difflib.get_close_matches(k, valid, n=1)
        hints.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    s = "s" if len(unknown) > 1 else ""
    raise OptionError(f"{where}() got unknown option{s} {', '.join(hints)}; valid options: {', '.join(valid)}")


def checked(values: Mapping[str, Any]) -> dict[str, Any]:
    """Every table option in ``values`` checked (others passed through); returns a new dict."""
    for k, v in values.items():
        if k in OPTIONS:
            OPTIONS[k].check(v)
    return dict(values)


def for_stage(values: Mapping[str, Any], stage: str) -> dict[str, Any]:
    """The entries of ``values`` that ``stage`` takes (for ``"scene"``, ``scene_format`` becomes ``format``)."""
    keep = set(names(stage))
    out = {k: v for k, v in values.items() if k in keep}
    if stage == "scene" and "scene_format" in out:
        out["format"] = out.pop("scene_format")
    return out


def from_cli(raw: Mapping[str, Any]) -> dict[str, Any]:
    """API values of the table options in ``raw`` (click parameter values by name; missing ones default)."""
    return {n: OPTIONS[n].from_cli(raw[n]) for n in OPTIONS if n in raw}


def to_cli(values: Mapping[str, Any], flags: Mapping[str, str] | None = None) -> list[str]:
    """Options as CLI flags (``{"beyond": "clamp", "strict_bifs": True}`` -> ``--beyond clamp --strict-bifs``).
    A name outside the table becomes ``--name-with-dashes VALUE`` (``flags`` may respell any)."""
    args: list[str] = []
    for name, value in values.items():
        opt = OPTIONS.get(name)
        if opt is None:
            opt = Option(name, "", "bool" if isinstance(value, bool) else "choice", None, "",
                         "--" + name.replace("_", "-"), ())
        if flags and name in flags:
            opt = Option(**{**opt.__dict__, "cli": flags[name]})
        args += opt.to_cli(value)
    return args


def markdown_table() -> str:
    """The docs' decisions table (docs/decoder.md): option, values (default first), decision, CLI, help."""
    rows = ["| option | values (default first) | decision | CLI | meaning |", "|---|---|---|---|---|"]
    for o in _TABLE:
        rows.append(f"| `{o.name}` | {o.values_doc} | {o.decision or '—'} | `{o.cli}` | {o.help} |")
    return "\n".join(rows) + "\n"


__all__ = ["OPTIONS", "Option", "OptionError", "STAGES", "names", "defaults", "choices", "check",
           "check_keywords", "checked", "for_stage", "from_cli", "to_cli", "markdown_table"]


@dataclass(frozen=True)
class DecoderOptions:
    """Option values as one object, split by stage for the functions that take them.

    values: API values by option name (only the options a command has).  given: the names set explicitly
    (on the command line), e.g. what ``mpeg4fa conformance`` lays over each case's own options.
    """

    values: Mapping[str, Any]
    given: frozenset[str] = frozenset()

    @classmethod
    def from_cli(cls, raw: Mapping[str, Any], given: Iterable[str] = ()) -> DecoderOptions:
        """From click values by parameter name (``mirror="off"``, ``fapu="ES0=69,..."``)."""
        return cls(checked(from_cli(raw)), frozenset(given))

    def _pick(self, *stages: str) -> dict[str, Any]:
        keep = names(*stages)
        return {k: v for k, v in self.values.items() if k in keep}

    def model(self) -> dict[str, Any]:
        """Keywords of :func:`mpeg4fa.load_model` (stages "scene" and "model")."""
        return self._pick("scene", "model")

    def stream(self) -> dict[str, Any]:
        """Keywords of :func:`mpeg4fa.fba.streams.read_stream` / ``iter_stream`` (stage "stream")."""
        return self._pick("stream")

    def decode(self) -> dict[str, Any]:
        """Keywords of :func:`mpeg4fa.decode` / ``decode_iter`` (stage "decode")."""
        return self._pick("decode")

    def explicit(self) -> dict[str, Any]:
        """Only the options given explicitly."""
        return {k: v for k, v in self.values.items() if k in self.given}

    def get(self, name: str, default: Any = None) -> Any:
        return self.values.get(name, default)


__all__ += ["DecoderOptions"]
