"""Safety limits for untrusted input: one :class:`Limits` object, one memory budget.

Every reader and every step that allocates in proportion to what an input *says* (instances of a USE'd
mesh, records of a .fap file, frames × points of a decode) checks its estimate against
:attr:`Limits.memory_budget` *before* allocating and refuses with a :class:`~mpeg4fa.errors.LimitError`
that gives the numbers.  The structural limits (nesting depth, nodes, expanded nodes, values per field,
input size) bound the scene parser itself.

The defaults are safe for untrusted input on a machine with a few GB of memory.  Override them

- per call: ``load(path, limits=Limits(memory_budget=8 << 30))`` (scene readers), ``read_fap(path,
  limits=...)``, ``FaceModel.from_scene(scene, limits=...)``;
- for the process: :func:`set_default_limits` or ``with limits_override(memory_budget=...)``;
- from the environment (the CLI included): ``MPEG4FA_MEMORY_BUDGET`` (bytes, or with a ``K``/``M``/``G``
  suffix, powers of 1024).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Iterator
from dataclasses import dataclass

from .errors import ValidationError

#: Longest numeric token (characters) any text reader converts; longer ones are refused (issue #29: no
#: regex or int() work proportional to a hostile digit run, and error messages stay short).
MAX_NUMBER_CHARS = 512
#: At most this many characters of a token are quoted in an error message.
MESSAGE_TOKEN_CHARS = 80

_DEFAULT_BUDGET = 2 << 30  # 2 GiB


@dataclass(frozen=True)
class Limits:
    """Safety limits (all enforced with a :class:`~mpeg4fa.errors.LimitError` that names the limit).

    Scene parser: ``max_depth`` node nesting depth; ``max_bytes`` input size in bytes (characters for
    ``parse``; also the decompressed size of ``.gz``); ``max_nodes`` nodes created (DEF'd or anonymous; a USE
    creates none); ``max_expanded_nodes`` nodes with every USE and PROTO instance expanded; ``max_values``
    numbers in one MF field.

    ``memory_budget`` (bytes): the one budget for the large arrays a call allocates in proportion to its
    input's claims: the records of a .fap file (:data:`FAP_RECORD_BYTES` each), the points of all mesh
    instances of a face model (:data:`POINT_BYTES` each), the morph targets of its tables, and the
    frames × points of a decode.  Peak memory of a call stays within a small multiple of it.
    """

    max_depth: int = 200
    max_bytes: int = 512 * 1024 * 1024
    max_nodes: int = 2_000_000
    max_expanded_nodes: int = 5_000_000
    max_values: int = 200_000_000
    memory_budget: int = _DEFAULT_BUDGET

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValidationError(f"Limits.{f.name} must be a positive integer, not {v!r}")

    def check_memory(self, need: int, what: str) -> None:
        """Raise :class:`~mpeg4fa.errors.LimitError` when ``need`` bytes (an estimate) exceed the budget."""
        if need > self.memory_budget:
            from .errors import LimitError

            raise LimitError(f"{what} needs about {_size(need)}, more than the memory budget of "
                             f"{_size(self.memory_budget)} (Limits.memory_budget; MPEG4FA_MEMORY_BUDGET)")


#: bytes per record a read .fap stream holds (frame int64, mask 68 bool, values 68 float32, viseme 4 and
#: expression 6 int16, record line int32), counted twice for the final concatenation
FAP_RECORD_BYTES = 2 * (8 + 68 + 68 * 4 + 4 * 2 + 6 * 2 + 4)
#: bytes per instanced mesh point a face model and its decode plan hold (float64 neutral, float32
#: instance copy and one float32 output frame, with room for temporaries)
POINT_BYTES = 64
#: bytes per mesh instance besides its points (model, plan and output objects)
INSTANCE_BYTES = 16 << 10
#: bytes per scene node copied by PROTO expansion, besides its field values
NODE_BYTES = 1024
#: bytes per morph target (one interval of one FaceDefMesh) a model and its plan hold, besides 24 per vertex
TARGET_BYTES = 1536
#: bytes per decoded point per frame (float32 x, y, z)
FRAME_POINT_BYTES = 12


def _size(n: int) -> str:
    for unit, k in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << k:
            return f"{n / (1 << k):.1f} {unit} ({n} bytes)"
    return f"{n} bytes"


def parse_size(text: str) -> int:
    """``"2G"``, ``"512M"``, ``"4096"`` → bytes (K, M, G, T: powers of 1024)."""
    s = text.strip().upper().removesuffix("B").removesuffix("I")
    mult = 1
    if s[-1:] in ("K", "M", "G", "T"):
        mult = 1 << (10 * ("KMGT".index(s[-1]) + 1))
        s = s[:-1]
    try:
        v = float(s) if len(s) <= 32 else float("nan")
    except ValueError:
        v = float("nan")
    if not v == v or v <= 0 or v * mult > 1 << 62:
        raise ValidationError(f"memory budget {text[:40]!r} is not a size (bytes, or a number with K, M, G "
                              f"or T)")
    return int(v * mult)


def _from_env() -> Limits:
    raw = os.environ.get("MPEG4FA_MEMORY_BUDGET", "").strip()
    return Limits(memory_budget=parse_size(raw)) if raw else Limits()


_default: Limits | None = None


def default_limits() -> Limits:
    """The process default: :func:`set_default_limits`'s, else ``Limits()`` with ``MPEG4FA_MEMORY_BUDGET``."""
    return _default if _default is not None else _from_env()


def set_default_limits(limits: Limits | None) -> None:
    """Set the process default (None: back to ``Limits()`` and the environment)."""
    global _default
    if limits is not None and not isinstance(limits, Limits):
        raise ValidationError(f"set_default_limits needs a Limits, not {type(limits).__name__}")
    _default = limits


@contextlib.contextmanager
def limits_override(**changes: int) -> Iterator[Limits]:
    """``with limits_override(memory_budget=1 << 30): ...`` — the default limits with some fields changed."""
    global _default
    saved = _default
    new = dataclasses.replace(default_limits(), **changes)
    _default = new
    try:
        yield new
    finally:
        _default = saved


def short_token(tok: str, n: int = MESSAGE_TOKEN_CHARS) -> str:
    """``tok`` for a message: at most ``n`` characters, with the full length when it was cut."""
    if len(tok) <= n:
        return tok
    return f"{tok[:n - 3]}... ({len(tok)} characters)"


__all__ = ["Limits", "default_limits", "set_default_limits", "limits_override", "MAX_NUMBER_CHARS",
           "FAP_RECORD_BYTES", "POINT_BYTES", "TARGET_BYTES", "INSTANCE_BYTES", "NODE_BYTES", "FRAME_POINT_BYTES", "parse_size", "short_token"]
