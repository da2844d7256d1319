"""Mutation fuzzing of the .fap reader (used by tests/test_fap_fuzz.py and benchmarks/fuzz_fap.py).

:func:`check` runs one input through the vectorised and the reference path and reports a *crash*: any
exception that is not an :class:`~mpeg4fa.errors.Mpeg4faError`, or the two paths disagreeing (different
streams, warnings or error positions).  :func:`inputs` yields mutated inputs from dialect seeds.
"""

from __future__ import annotations

import io
import random
import traceback
from typing import Any
from collections.abc import Iterator

import numpy as np

from ..errors import Mpeg4faError
from ..fap.reader import iter_fap, parse_fap
from ..fap.stream import FapStream

_TOKENS = [
    "0", "1", "-1", "2", "63", "64", "14", "15", "7", "-0", "+5", "0.5", ".5", "5.", "1e3", "1E-3", "1e999",
    "-1e999", "1e300", "nan", "NaN", "inf", "-inf", "Infinity", "1_000", "0x10", "١", "1,5", "--1", "1-2",
    "1.2.3", "e5", ".", "-", "+", "12.0", "131050", "101010", "99999999999999999999", "4320", "4321", "7440",
    "7441", "316200", "316201", "#", "2.0", "2.1", "2.2", "3.1", "3.2", "\x00", "\u00e9", "\ufeff", "\x0c",
    "25", "10000",
]
_SEPS = [" ", "\t", "  ", " \t", "\n", "\r\n", "\r", ""]


def _mask(rng: random.Random, n: int = 68, p: float = 0.3) -> str:
    toks = ["1" if rng.random() < p else "0" for _ in range(n)]
    return " ".join(toks)


def seeds(rng: random.Random, n: int = 24) -> list[str]:
    """Small valid inputs in the dialects of D14 (and a few near-valid ones)."""
    out = []
    for k in range(n):
        frames = rng.randint(0, 4)
        eol = rng.choice(["\n", "\r\n", "\r"])
        version = rng.choice(["2.0", "2.1", "2.2", "2.1", "1.9"])
        name = rng.choice(["x", "AU Interpolation_3.fap", r"C:\Users\b\TempFile", "eyes.fap", "a b c"])
        lines = []
        if rng.random() < 0.3:
            lines.append("# comment")
        lines.append(f"{version} {name} {rng.choice(['25', '29.97', '5', '2'])} {rng.choice([frames, 10000])}")
        f = rng.randint(0, 3)
        for _ in range(frames):
            m = ["1" if rng.random() < 0.15 else "0" for _ in range(68)]
            if rng.random() < 0.2:
                m.append("0")
            lines.append(" ".join(m) + rng.choice(["", " ", "\t"]))
            vals = [str(f)]
            single = m[0] == "1" and rng.random() < 0.4
            if m[0] == "1":
                vals += [str(rng.randint(0, 14))] if single else [
                    str(rng.randint(0, 14)), str(rng.randint(0, 14)), str(rng.randint(0, 63)), str(rng.randint(0, 1))]
            if m[1] == "1":
                vals += [str(rng.randint(0, 6)), str(rng.randint(0, 63)), str(rng.randint(0, 6)),
                         str(rng.randint(0, 63)), str(rng.randint(0, 1)), str(rng.randint(0, 1))]
            for _c in range(sum(x == "1" for x in m[2:68])):
                vals.append(rng.choice([str(rng.randint(-200, 200)), f"{rng.uniform(-50, 50):.3f}",
                                        f"{rng.uniform(-1, 1):.2e}"]))
            lines.append(rng.choice([" ", "\t"]).join(vals) + rng.choice(["", " "]))
            f += rng.randint(1, 3)
            if rng.random() < 0.1:
                lines.append("")
        out.append(eol.join(lines) + rng.choice([eol, ""]))
    return out


def mutate(rng: random.Random, text: str) -> str | bytes:
    """One to three random edits at the byte, token or line level."""
    for _ in range(rng.randint(1, 3)):
        r = rng.random()
        if not text:
            text = rng.choice(_TOKENS)
        if r < 0.35:                                     # token replacement
            toks = text.split(" ")
            i = rng.randrange(len(toks))
            toks[i] = rng.choice(_TOKENS) + (toks[i][-1:] if toks[i][-1:] in ("\n", "\r") else "")
            text = " ".join(toks)
        elif r < 0.5:                                    # separator change
            i = rng.randrange(len(text))
            text = text[:i] + rng.choice(_SEPS) + text[i + 1:]
        elif r < 0.7:                                    # line edits
            lines = text.split("\n")
            i = rng.randrange(len(lines))
            op = rng.randrange(4)
            if op == 0:
                del lines[i]
            elif op == 1:
                lines.insert(i, lines[rng.randrange(len(lines))])
            elif op == 2:
                j = rng.randrange(len(lines))
                lines[i], lines[j] = lines[j], lines[i]
            else:
                lines.insert(i, rng.choice(["", "# c", "   ", _mask(rng), _mask(rng, 69), _mask(rng, 67)]))
            text = "\n".join(lines)
        elif r < 0.85:                                   # delete / duplicate a range
            i = rng.randrange(len(text))
            j = min(len(text), i + rng.randint(1, 20))
            text = text[:i] + text[j:] if rng.random() < 0.5 else text[:j] + text[i:j] + text[j:]
        else:                                            # raw bytes
            b = bytearray(text.encode("utf-8", "surrogatepass"))
            if b:
                i = rng.randrange(len(b))
                b[i] = rng.choice([0, 0xFF, 0xC3, 0x80, 0x0D, 0x0A, 0x09, 0x20, rng.randrange(256)])
            return bytes(b)
    return text


def inputs(rng: random.Random) -> Iterator[str | bytes]:
    pool = seeds(rng)
    while True:
        base = rng.choice(pool)
        yield base if rng.random() < 0.02 else mutate(rng, base)


def _pos(location_text: str) -> tuple:
    """(line, col) from a ``f.fap:L:C`` location."""
    head = location_text.split(": ", 1)[0].split(":")
    try:
        return int(head[1]), int(head[2])
    except (IndexError, ValueError):
        return None, None


def _outcome(data: str | bytes, slow: bool, **kw):
    try:
        s = parse_fap(data, "f.fap", _force_slow=slow, **kw)
    except Mpeg4faError as e:
        return ("error", type(e).__name__, e.location(), str(e))
    return ("ok", s, [str(w) for w in s.warnings])


def _streamed(data: str | bytes, **kw):
    """iter_fap over the same bytes in chunks of 2 records: (frames, values, lines) or the error position."""
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    try:
        parts = list(iter_fap(io.BytesIO(raw), chunk=2, **kw))
    except Mpeg4faError as e:
        return ("error", getattr(e, "lineno", None), getattr(e, "colno", None), getattr(e, "msg", str(e)))
    s = FapStream.concatenate(parts)
    lines = s.record_lines.tolist() if s.record_lines is not None else None
    return ("ok", s.frame_numbers.tolist(), s.values.tobytes(), lines, s.viseme.tobytes())


def check(data: str | bytes, streamed: bool = True, **kw) -> str | None:
    """None when the input parsed or raised an Mpeg4faError identically on both paths (and, with
    ``streamed``, through :func:`iter_fap` in small chunks), else a report."""
    try:
        fast = _outcome(data, False, **kw)
        slow = _outcome(data, True, **kw)
        chunked = _streamed(data, **kw) if streamed else None
    except Exception:  # noqa: BLE001 - this is what the fuzzer looks for
        return f"{data!r}\n{traceback.format_exc()}"
    if chunked is not None:
        if fast[0] == "error":
            e = fast
            want = ("error",) + _pos(e[2])
            got = chunked[:3] if chunked[0] == "error" else chunked[:1]
            if got != want[:3]:
                return f"{data!r}\niter_fap differs: {chunked!r} vs bulk {fast!r}"
        else:
            s = fast[1]
            want_ok = ("ok", s.frame_numbers.tolist(), s.values.tobytes(), s.record_lines.tolist(),
                       s.viseme.tobytes())
            if chunked != want_ok:
                return f"{data!r}\niter_fap differs from the bulk reader: {chunked[:1]!r}"
    if fast[0] != slow[0]:
        return f"{data!r}\npaths disagree: fast {fast[0]} {fast[1:]!r}, reference {slow[0]} {slow[1:]!r}"
    if fast[0] == "error":
        if fast != slow:
            return f"{data!r}\nerrors differ: fast {fast!r}, reference {slow!r}"
        return None
    a, b = fast[1], slow[1]
    if not (a == b and np.array_equal(a.record_lines, b.record_lines)
            and np.array_equal(a.values, b.values) and fast[2] == slow[2]):
        return f"{data!r}\nresults differ: warnings {fast[2]!r} vs {slow[2]!r}"
    return None


def run(n: int | None = None, seconds: float | None = None, seed: int = 0) -> tuple[int, list[str]]:
    """Fuzz until ``n`` inputs or ``seconds`` have passed; returns (inputs tried, crash reports)."""
    import time

    rng = random.Random(seed)
    t_end = time.monotonic() + seconds if seconds else None
    crashes: list[str] = []
    tried = 0
    modes: list[dict[str, Any]] = [{}, {"lenient": True}, {"range_check": "strict"}, {"v20_divisor": 20}]
    for data in inputs(rng):
        if n is not None and tried >= n:
            break
        if t_end is not None and (tried & 63) == 0 and time.monotonic() > t_end:
            break
        rep = check(data, **modes[tried % len(modes)])
        tried += 1
        if rep:
            crashes.append(rep)
    return tried, crashes
