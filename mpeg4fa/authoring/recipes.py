"""Authoring recipes: one per FAP (``facedefs/faps.toml``) and the low-level FAP values of each viseme and
expression (``facedefs/highlevel.toml``).  Format: ``docs/model.md`` ("Recipes").

Recipes are read from the ``facedefs/`` data folder (:func:`mpeg4fa._data.data_dir`: the wheel's
``mpeg4fa._facedefs``, or the checkout's top-level folder).
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .. import spec
from .._data import data_dir
from ..errors import ValidationError
from .kinds import KINDS as _KIND_TABLE
from .lengths import length  # noqa: F401  (re-exported: recipe lengths)

#: the recipe kinds: the names of the one registry (:data:`mpeg4fa.authoring.kinds.KINDS`)
KINDS = tuple(_KIND_TABLE)


def facedefs_dir():
    """The recipes folder as an importlib.resources Traversable (:func:`mpeg4fa._data.data_dir`)."""
    return data_dir("facedefs")


def models_dir():
    """The default-model folder as an importlib.resources Traversable."""
    return data_dir("models")


def _read_toml(name: str, path: str | Path | None = None) -> tuple[dict[str, Any], str]:
    if path is not None:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise ValidationError(f"cannot read recipes {p}: {exc.strerror}", source=str(p)) from None
        src = str(p)
    else:
        res = facedefs_dir().joinpath(name)
        text = res.read_text(encoding="utf-8")
        src = f"facedefs/{name}"
    try:
        return tomllib.loads(text), src
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)
        col = getattr(exc, "colno", None)
        raise ValidationError(f"invalid TOML: {exc}", source=src, line=line, col=col) from None


def _mirror_label(label: str) -> str:
    if label in ("mid",):
        return label
    m = spec.feature_point(label).mirror
    return m or label


def _mirror_recipe(r: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(r)
    for key in ("fixed", "hat", "one", "curve"):
        if key in out:
            out[key] = [_mirror_label(x) for x in out[key]]
    for key in ("lead", "partner"):
        if key in out:
            out[key] = _mirror_label(out[key])
    if isinstance(out.get("direction"), list):
        d = list(out["direction"])
        d[0] = -d[0]
        out["direction"] = d
    for seg in out.get("segments", []):
        if isinstance(seg.get("direction"), list):
            seg["direction"][0] = -seg["direction"][0]
    return out


def load_fap_recipes(path: str | Path | None = None) -> dict[int, dict[str, Any]]:
    """The 66 low-level FAP recipes (3..68), defaults and mirrors resolved; ValidationError on bad data."""
    data, src = _read_toml("faps.toml", path)
    defaults = data.get("defaults", {})
    table = data.get("fap", {})
    if not isinstance(table, dict):
        raise ValidationError(f"{src}: [fap.N] tables expected")
    raw: dict[int, dict[str, Any]] = {}
    for key, r in table.items():
        try:
            f = int(key)
        except ValueError:
            raise ValidationError(f"{src}: [fap.{key}]: the key must be a FAP number 3..68") from None
        if not 3 <= f <= 68:
            raise ValidationError(f"{src}: [fap.{key}]: FAP number outside 3..68")
        raw[f] = dict(r)
    out: dict[int, dict[str, Any]] = {}
    for f in range(3, 69):
        if f not in raw:
            raise ValidationError(f"{src}: no recipe for FAP {f} ({spec.fap(f).name})")
        r = raw[f]
        if "mirror" in r:
            m = int(r["mirror"])
            if m not in raw or "mirror" in raw[m]:
                raise ValidationError(f"{src}: [fap.{f}] mirror = {m} must name a FAP with its own recipe")
            base = _mirror_recipe(raw[m])
            base.pop("lead", None)
            base.update({k: v for k, v in r.items() if k != "mirror"})
            r = base
        full = dict(defaults)
        full.update(r)
        full.setdefault("lead", spec.fap(f).fdp_point)
        if full.get("kind") not in KINDS:
            raise ValidationError(f"{src}: [fap.{f}] kind = {full.get('kind')!r}; expected one of {', '.join(KINDS)}")
        for lab in [full["lead"], *full.get("fixed", []), *full.get("hat", []), *full.get("curve", [])]:
            if lab != "mid":
                try:
                    spec.feature_point(lab)
                except Exception:
                    raise ValidationError(f"{src}: [fap.{f}] unknown feature point {lab!r}") from None
        full["fap"] = f
        out[f] = full
    return out


def load_highlevel(path: str | Path | None = None) -> tuple[dict[int, dict[int, float]], dict[int, dict[int, float]]]:
    """Visemes 1..14 and expressions 1..6 as {number: {fap_id: value}} (low-level FAP values, FAPU units)."""
    data, src = _read_toml("highlevel.toml", path)
    res = []
    for group, count in (("viseme", 14), ("expression", 6)):
        tab = data.get(group, {})
        got: dict[int, dict[int, float]] = {}
        for n in range(1, count + 1):
            entry = tab.get(str(n))
            if entry is None:
                raise ValidationError(f"{src}: no [{group}.{n}] table")
            vals = {}
            for k, v in entry.get("faps", {}).items():
                fid = int(k)
                if not 3 <= fid <= 68:
                    raise ValidationError(f"{src}: [{group}.{n}] FAP {k} outside 3..68")
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                    raise ValidationError(f"{src}: [{group}.{n}] FAP {k}: value must be a finite number")
                vals[fid] = float(v)
            got[n] = vals
        res.append(got)
    return res[0], res[1]
