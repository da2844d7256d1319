"""One loader for FAP streams in either form: an ASCII ``.fap`` file or an FBA bitstream, told apart by the
bitstream's start code 0x000001BA (or the legacy 0x00000101), never by the file suffix (issue 21).

- :func:`read_stream` / :func:`iter_stream`: a path or file -> FapStream (chunks); the options of both readers
  are accepted, each applied where it means something (``lenient``/``v20_divisor`` for .fap,
  ``alphabet_defaults``/``legacy_start_codes`` for bitstreams, ``range_check`` for both);
- :func:`write_stream`: .fap text, or a bitstream when the output suffix is ``.fba`` (or ``format="fba"``);
- :func:`describe_fba`: what ``mpeg4fa info`` prints for a bitstream.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from typing import IO

from ..errors import ParseError, ValidationError
from ..fap import FapStream
from .reader import FbaInfo, is_fba, iter_fba, read_fba
from .tables import DEFAULT_QUANT

#: Output formats of :func:`write_stream`.
STREAM_FORMATS = ("fap", "fba")


def sniff(path: str | os.PathLike | IO[bytes]) -> bool:
    """True when ``path`` holds an FBA bitstream (its first 4 bytes are an FBA object start code)."""
    if isinstance(path, (str, os.PathLike)):
        try:
            if not stat.S_ISREG(os.stat(path).st_mode):
                return False       # a pipe (`decode <(cat x.fap)`): peeking would consume it; read as .fap text
            with open(path, "rb") as f:
                head = f.read(4)
        except OSError as exc:
            raise ParseError(f"cannot read: {exc.strerror or exc}", source=os.fspath(path)) from None
        return is_fba(head)
    if hasattr(path, "peek"):
        return is_fba(path.peek(4)[:4])
    if hasattr(path, "seek") and hasattr(path, "tell"):
        pos = path.tell()
        head = path.read(4)
        path.seek(pos)
        return isinstance(head, bytes) and is_fba(head)
    return False


def read_stream(path: str | os.PathLike | IO[bytes], *, lenient: bool = False, range_check: str = "default",
                v20_divisor: float = 1, alphabet_defaults: str = "per_intra",
                legacy_start_codes: str = "accept", info: FbaInfo | None = None, **unknown) -> FapStream:
    """A whole FAP stream from a .fap file or an FBA bitstream (detected by its start code).  The options are
    those of :data:`mpeg4fa.options.OPTIONS` (stage "stream")."""
    if unknown:
        from .. import options as _options

        _options.check_keywords("read_stream", unknown, _options.names("stream") + ("info",))
    if sniff(path):
        return read_fba(path, alphabet_defaults=alphabet_defaults, legacy_start_codes=legacy_start_codes,
                        range_check=range_check, info=info)
    from ..fap import read_fap

    return read_fap(path, lenient=lenient, range_check=range_check, v20_divisor=v20_divisor)


def iter_stream(path: str | os.PathLike | IO[bytes], chunk: int = 4096, *, lenient: bool = False,
                range_check: str = "default", v20_divisor: float = 1, alphabet_defaults: str = "per_intra",
                legacy_start_codes: str = "accept") -> Iterator[FapStream]:
    """A FAP stream (either form) as FapStream chunks of at most ``chunk`` frames, in bounded memory."""
    if sniff(path):
        return iter_fba(path, chunk, alphabet_defaults=alphabet_defaults, legacy_start_codes=legacy_start_codes,
                        range_check=range_check)
    from ..fap import iter_fap

    return iter_fap(path, chunk, lenient=lenient, range_check=range_check, v20_divisor=v20_divisor)


def stream_format(path: str | os.PathLike, fmt: str | None = None) -> str:
    """The output format for ``path``: ``fmt`` when given, else ``fba`` for a ``.fba`` suffix, else ``fap``."""
    if fmt is not None:
        if fmt not in STREAM_FORMATS:
            raise ValidationError(f"stream format must be one of {', '.join(STREAM_FORMATS)}, not {fmt!r}")
        return fmt
    return "fba" if os.fspath(path).lower().endswith(".fba") else "fap"


def write_stream(stream: FapStream, path: str | os.PathLike, *, fmt: str | None = None,
                 quant: int = DEFAULT_QUANT,
                 intra_every: int | None = None, alphabet_defaults: str = "per_intra",
                 reconstructed: str | os.PathLike | None = None) -> FapStream:
    """Write ``stream`` as .fap text or as an FBA bitstream (:func:`stream_format`), atomically.  Returns what
    a reader of the file gets: ``stream`` itself for .fap, the reconstruction for a bitstream."""
    if stream_format(path, fmt) == "fba":
        from .writer import write_fba

        return write_fba(stream, path, quant=quant, intra_every=intra_every, alphabet_defaults=alphabet_defaults,
                         reconstructed=reconstructed)
    from ..fap import write_fap

    write_fap(stream, path)
    return stream


def describe_fba(path: str | os.PathLike, **options) -> dict:
    """The .fap summary of a bitstream (:func:`mpeg4fa.fap.describe`) plus its coding figures: planes, intra
    planes, fap_quant, bytes, bit rate in bit/s."""
    from ..fap import describe

    info = FbaInfo()
    s = read_fba(path, info=info, **options)
    d = describe(s)
    d["format"] = "fba"
    d["bitstream"] = info.as_dict()
    return d


def describe_fba_text(d: dict) -> str:
    from ..fap import describe_text

    b = d["bitstream"]
    q = ", ".join(str(x) for x in b["fap_quant"]) or "-"
    lines = [describe_text(d),
             f"bitstream: {b['planes']} planes, {b['intra_planes']} intra; fap_quant {q}; {b['bytes']} bytes; "
             f"bit rate {b['bit_rate_bps']:.0f} bit/s"]
    extra = [f"{b[k]} {k.replace('_', ' ')}" for k in ("new_bounds_planes", "time_codes", "plane_start_codes",
                                                      "legacy_start_codes") if b[k]]
    if extra:
        lines.append("  " + ", ".join(extra))
    return "\n".join(lines)
