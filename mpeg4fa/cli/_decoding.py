"""The decoder options of :data:`mpeg4fa.options.OPTIONS` as click options, one decorator for every command
that decodes (or reads a scene or a FAP stream): the same flags, help and checks everywhere."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import click

from .. import options as _options


def click_option(opt: _options.Option) -> Callable:
    """The click option of one table row (``--unmasked``, ``--mirror off|on|lr|io``, ``--lenient`` ...)."""
    where = f" ({opt.decision})" if opt.decision else ""
    kw: dict[str, Any] = {"help": opt.help.rstrip(".") + where + "."}
    if opt.kind == "bool":
        kw.update(is_flag=True, default=False)
    elif opt.kind in ("choice", "mirror"):
        kw.update(type=click.Choice(list(opt.choices)), default=opt.cli_default, show_default=True)
    elif opt.kind == "number":
        kw.update(type=click.FloatRange(min=0, min_open=True), default=float(opt.default), show_default=True)
    elif opt.kind == "fapu":
        kw.update(default=None, metavar="ES0=..,IRISD0=..,ENS0=..,MNS0=..,MW0=..")
    else:
        kw.update(default=None, metavar="DEF")
    return click.option(opt.cli, opt.name, **kw)


def option_names(*stages: str, include: tuple[str, ...] = (), exclude: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The table options of ``stages`` plus ``include``, less ``exclude``, in table order."""
    want = set(_options.names(*stages) if stages else ()) | set(include)
    return tuple(n for n in _options.OPTIONS if n in want and n not in exclude)


def decoding_options(*stages: str, include: tuple[str, ...] = (), exclude: tuple[str, ...] = ()) -> Callable:
    """Add the table's options of ``stages`` (``"scene"``, ``"model"``, ``"stream"``, ``"decode"``) to a
    click command; the callback gets them as one keyword, ``decoding``: a :class:`mpeg4fa.options.
    DecoderOptions` (``.model()``, ``.stream()``, ``.decode()`` keywords; ``.given``: the flags set)."""
    picked = option_names(*stages, include=include, exclude=exclude)

    def deco(f: Callable) -> Callable:
        @functools.wraps(f)
        def wrapper(*args: Any, **kw: Any) -> Any:
            ctx = click.get_current_context()
            raw = {n: kw.pop(n) for n in picked}
            given = [n for n in picked if ctx.get_parameter_source(n) not in
                     (None, click.core.ParameterSource.DEFAULT, click.core.ParameterSource.DEFAULT_MAP)]
            kw["decoding"] = _options.DecoderOptions.from_cli(raw, given)
            return f(*args, **kw)

        for name in reversed(picked):
            wrapper = click_option(_options.OPTIONS[name])(wrapper)
        return wrapper

    return deco
