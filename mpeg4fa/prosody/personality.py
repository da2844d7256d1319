"""Personality files: the TOML that says how a face moves with its speech (``facedefs/prosody/*.toml``).

:func:`load_personality` reads and checks one (the shipped ``default``, another shipped name, or a path);
every bad entry is a :class:`~mpeg4fa.errors.ValidationError` at ``file:line:col`` of its value (unknown
keys, wrong types, probabilities outside 0..1, an axis mix that does not sum to 1, bad distributions).
A file may set only some keys: the others come from the default (``extends = "default"`` is implied).
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..errors import ValidationError

# key -> kind: prob (0..1), pos (≥ 0 number), num, dist, str, int, probs (list of probs), ints, nums2 (2 numbers
# lo ≤ hi), pos3 (3 positive numbers)
SCHEMA: dict[str, dict[str, str]] = {
    "": {"name": "str", "seed": "int", "extends": "str"},
    "accent": {"nod": "prob", "overshoot": "prob", "swing": "prob", "repeat": "prob", "span_phones": "ints",
               "span_weights": "probs", "lead_phones": "int", "phone_s": "pos"},
    "axis": {"x": "prob", "y": "prob", "z": "prob", "xy": "prob"},
    "amplitude": {"x": "dist", "y": "dist", "z": "dist", "down": "prob", "strength_floor": "prob"},
    "overshoot": {"ratio": "dist", "main": "prob"},
    "swing": {"drift_s": "dist", "abrupt_return": "prob", "return_s": "pos"},
    "initial": {"probability": "prob", "down": "dist", "up": "dist", "down_s": "pos", "up_s": "pos",
                "lead_s": "pos"},
    "brows": {"accent": "prob", "accent_raise": "dist", "question_raise": "dist", "inner": "pos",
              "middle": "pos", "outer": "pos", "squeeze": "num", "rise_s": "pos", "fall_s": "pos"},
    "blink": {"rest_per_min": "pos", "conversation_per_min": "pos", "range_per_min": "nums2",
              "word_start": "prob", "snap_s": "pos", "min_gap_s": "pos", "close_s": "dist", "hold_s": "dist",
              "open_s": "dist", "close_top": "pos", "close_bottom": "pos"},
    "gaze": {"speech_per_min": "pos", "idle_per_min": "pos", "yaw": "dist", "pitch": "dist", "move_s": "pos",
             "return_on_accent": "prob"},
    "idle": {"head": "pos", "periods_s": "pos3", "speech_scale": "pos"},
    "limits": {"head": "pos"},
}
_DIST_KEYS = {"uniform": ("min", "max"), "normal": ("mean", "sd", "min", "max"),
              "lognormal": ("median", "sigma", "min", "max")}


@dataclass(frozen=True)
class Dist:
    """A distribution of one parameter: ``kind`` const / uniform / normal / lognormal, truncated to
    [lo, hi] (normal, lognormal: clipped)."""

    kind: str
    a: float = 0.0      # const value, uniform/normal min... see sample()
    b: float = 0.0
    lo: float = -math.inf
    hi: float = math.inf

    def sample(self, rng: np.random.Generator) -> float:
        if self.kind == "const":
            return self.a
        if self.kind == "uniform":
            return float(rng.uniform(self.lo, self.hi))
        if self.kind == "normal":
            x = float(rng.normal(self.a, self.b))
        else:
            x = float(self.a * math.exp(self.b * rng.standard_normal()))
        return min(max(x, self.lo), self.hi)

    @property
    def typical(self) -> float:
        """The centre: the constant, the mid-range, the mean or the median."""
        return self.a if self.kind != "uniform" else 0.5 * (self.lo + self.hi)


class Personality:
    """A checked personality: ``p["accent"]["nod"]`` etc. (distributions as :class:`Dist`); ``source``."""

    def __init__(self, data: dict[str, Any], source: str) -> None:
        self.data = data
        self.source = source
        self.name = str(data.get("name", ""))
        self.seed = int(data.get("seed", 0))

    def __getitem__(self, table: str) -> dict[str, Any]:
        return self.data[table]

    def __repr__(self) -> str:
        return f"Personality({self.name!r}, {self.source})"


def _locate(text: str, table: str, key: str, sub: str | None = None) -> tuple[int | None, int | None]:
    """(line, col) of the value of ``key`` in ``[table]`` (``sub``: a key of its inline table; ``"="``: the
    key itself)."""
    cur = ""
    for ln, line in enumerate(text.splitlines(), 1):
        m = re.match(r"\s*\[\s*([A-Za-z0-9_.-]+)\s*\]", line)
        if m:
            cur = m.group(1)
            continue
        m = re.match(r"\s*[\"']?%s[\"']?\s*=\s*" % re.escape(key), line)
        if m and cur == table:
            if sub == "=":
                return ln, len(line) - len(line.lstrip()) + 1
            if sub:
                m2 = re.search(r"[{,]\s*%s\s*=\s*" % re.escape(sub), line[m.end():])
                return ln, m.end() + (m2.end() if m2 else 0) + 1
            return ln, m.end() + 1
    return None, None


def _locate_table(text: str, table: str) -> tuple[int | None, int | None]:
    for ln, line in enumerate(text.splitlines(), 1):
        if re.match(r"\s*\[\s*%s\s*\]" % re.escape(table), line):
            return ln, line.index("[") + 2
    return None, None


def _toml(text: str, source: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
        msg = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(exc)) or "invalid TOML"
        raise ValidationError(f"invalid TOML: {msg}", source=source, line=int(m.group(1)) if m else 1,
                              col=int(m.group(2)) if m else 1) from None


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _check_value(kind: str, v: Any, where: str) -> tuple[Any, str | None, str | None]:
    """(checked value, error message or None, inline-table key the error is at)."""
    if kind == "str":
        return v, None if isinstance(v, str) else f"{where} must be a string", None
    if kind == "int":
        ok = isinstance(v, int) and not isinstance(v, bool) and v >= 0
        return v, None if ok else f"{where} must be a whole number ≥ 0, not {v!r}", None
    if kind in ("prob", "pos", "num"):
        if not _number(v):
            return v, f"{where} must be a finite number, not {v!r}", None
        if kind == "prob" and not 0 <= v <= 1:
            return v, f"{where} = {v} is a probability: it must be within 0..1", None
        if kind == "pos" and v < 0:
            return v, f"{where} = {v} must not be negative", None
        return float(v), None, None
    if kind in ("ints", "probs", "nums2", "pos3"):
        if not isinstance(v, list) or not v or not all(_number(x) for x in v):
            return v, f"{where} must be a list of numbers", None
        if kind == "ints" and not all(isinstance(x, int) and x >= 1 for x in v):
            return v, f"{where} must be whole numbers ≥ 1", None
        if kind == "probs" and not all(0 <= x <= 1 for x in v):
            return v, f"{where} must be probabilities within 0..1", None
        if kind == "nums2" and not (len(v) == 2 and 0 <= v[0] <= v[1]):
            return v, f"{where} must be [low, high] with 0 ≤ low ≤ high", None
        if kind == "pos3" and not (len(v) == 3 and all(x > 0 for x in v)):
            return v, f"{where} must be three positive numbers", None
        return [float(x) if kind != "ints" else int(x) for x in v], None, None
    # dist
    if _number(v):
        return Dist("const", float(v), 0.0, float(v), float(v)), None, None
    if not isinstance(v, dict):
        return v, f"{where} must be a number or a distribution table {{dist = \"uniform\", ...}}", None
    kind_ = v.get("dist")
    if kind_ not in _DIST_KEYS:
        return v, f"{where}: dist must be one of {', '.join(_DIST_KEYS)}, not {kind_!r}", "dist"
    need = _DIST_KEYS[kind_]
    for k in v:
        if k != "dist" and k not in need:
            return v, f"{where}: unknown key {k!r} for a {kind_} distribution (expected {', '.join(need)})", k
    for k in need:
        if k not in v:
            return v, f"{where}: a {kind_} distribution needs {k!r}", "dist"
        if not _number(v[k]):
            return v, f"{where}.{k} must be a finite number, not {v[k]!r}", k
    lo, hi = float(v["min"]), float(v["max"])
    if lo > hi:
        return v, f"{where}: min {lo:g} is above max {hi:g}", "min"
    if kind_ == "uniform":
        return Dist("uniform", lo, hi, lo, hi), None, None
    if kind_ == "normal":
        if v["sd"] < 0:
            return v, f"{where}.sd must not be negative", "sd"
        return Dist("normal", float(v["mean"]), float(v["sd"]), lo, hi), None, None
    if v["median"] <= 0 or v["sigma"] < 0:
        return v, f"{where}: a lognormal needs median > 0 and sigma ≥ 0", "median" if v["median"] <= 0 else "sigma"
    return Dist("lognormal", float(v["median"]), float(v["sigma"]), lo, hi), None, None


def parse_personality(text: str, source: str = "<personality>", base: dict[str, Any] | None = None) -> Personality:
    """Check the TOML ``text`` of a personality (keys it leaves out come from ``base``, the raw default)."""
    raw = _toml(text, source)
    out: dict[str, Any] = {t: dict(base.get(t, {})) if base else {} for t in SCHEMA if t}
    out.update({k: v for k, v in (base or {}).items() if k in SCHEMA[""]})

    def fail(msg: str, table: str, key: str | None, sub: str | None = None) -> NoReturn:
        line, col = _locate(text, table, key, sub) if key else _locate_table(text, table)
        raise ValidationError(msg, source=source, line=line or 1, col=col or 1)

    for k, v in raw.items():
        if k in SCHEMA[""]:
            val, err, _ = _check_value(SCHEMA[""][k], v, k)
            if err:
                fail(err, "", k)
            out[k] = val
        elif k in SCHEMA:
            if not isinstance(v, dict):
                fail(f"{k} must be a table [{k}]", "", k)
            for kk, vv in v.items():
                kind = SCHEMA[k].get(kk)
                if kind is None:
                    fail(f"unknown key {kk!r} in [{k}] (expected one of {', '.join(SCHEMA[k])})", k, kk, "=")
                val, err, sub = _check_value(kind, vv, f"{k}.{kk}")
                if err:
                    fail(err, k, kk, sub)
                out[k][kk] = val
        else:
            tables = ", ".join(t for t in SCHEMA if t)
            line, col = _locate_table(text, k)
            if line is None:
                line, col = _locate(text, "", k)
            raise ValidationError(f"unknown table or key {k!r} (expected one of {tables}, name, seed)",
                                  source=source, line=line or 1, col=col or 1)
    if base is None:
        for t, keys in SCHEMA.items():
            for k in keys:
                if t and k not in out[t]:
                    raise ValidationError(f"[{t}] needs {k!r}", source=source, line=1, col=1)
    # cross-field rules
    a = out["accent"]
    if a["nod"] + a["overshoot"] + a["swing"] > 1 + 1e-9:
        key = next((k for k in ("swing", "overshoot", "nod") if k in raw.get("accent", {})), "nod")
        fail(f"accent.nod + overshoot + swing = {a['nod'] + a['overshoot'] + a['swing']:g} is more than 1",
             "accent", key)
    if len(a["span_phones"]) != len(a["span_weights"]) or sum(a["span_weights"]) <= 0:
        fail("accent.span_weights needs one positive-sum weight per span_phones entry", "accent",
             "span_weights" if "span_weights" in raw.get("accent", {}) else "span_phones")
    ax = out["axis"]
    if abs(sum(ax.values()) - 1) > 0.01:
        key = next(iter(raw.get("axis", {})), "x")
        fail(f"axis shares x + y + z + xy = {sum(ax.values()):g} must sum to 1", "axis", key)
    return Personality(out, source)


def personality_names() -> list[str]:
    """The shipped personalities (``facedefs/prosody/<name>.toml``)."""
    d = _folder()
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def _folder():
    from .._data import data_dir

    return data_dir("facedefs").joinpath("prosody")


@functools.lru_cache(maxsize=8)
def _shipped(name: str) -> tuple[str, str]:
    res = _folder().joinpath(f"{name}.toml")
    return res.read_text(encoding="utf-8"), f"facedefs/prosody/{name}.toml"


@functools.lru_cache(maxsize=1)
def _default() -> Personality:
    return parse_personality(*_shipped("default"))


def _default_raw() -> dict[str, Any]:
    return _default().data


def load_personality(what: str | Path | None = None) -> Personality:
    """``None``/``"default"``: the shipped default; a shipped name; else a path to a TOML file."""
    if what is None or str(what) in ("default", "on"):
        return _default()
    p = Path(what)
    if not p.suffix and str(what) in personality_names():
        text, src = _shipped(str(what))
        return parse_personality(text, src, base=_default_raw())
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValidationError(f"cannot read personality: {exc.strerror or exc}", source=str(p)) from None
    except UnicodeDecodeError:
        raise ValidationError("personality is not UTF-8 text", source=str(p), line=1, col=1) from None
    return parse_personality(text, str(p), base=_default_raw())
