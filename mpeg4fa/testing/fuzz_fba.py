"""Fuzzing helpers for the FBA bitstream reader (tests/test_fba_errors.py, benchmarks/fuzz_fba.py): valid
seed streams and mutations of them; any exception other than mpeg4fa's error types is a bug."""

from __future__ import annotations

import numpy as np

from ..errors import Mpeg4faError
from ..fap import FapStream
from ..fba.reader import read_fba
from ..fba.writer import encode_fba


def seeds() -> list[bytes]:
    """A few valid streams: low-level FAPs, FAP 1/2, gaps, several quantisers."""
    out = []
    rng = np.random.default_rng(1)
    for q, T in ((1, 12), (0, 4), (4, 8), (31, 6)):
        s = FapStream.empty(T, fps=25.0)
        s.frame_numbers = np.cumsum(rng.integers(1, 4, T)) - 1
        for f in (3, 4, 19, 31, 48, 52, 63):
            s.set_fap(f, np.cumsum(rng.normal(0, 20, T)).astype(np.float32))
        s.mask[T // 2:, 0] = True
        s.viseme[T // 2:] = [3, 8, 40, 1]
        s.mask[T // 3:, 1] = True
        s.expression[T // 3:] = [1, 50, 6, 10, 0, 1]
        out.append(encode_fba(s, quant=q, intra_every=4)[0])
    return out


def mutate(data: bytes, rng: np.random.Generator) -> bytes:
    """One random mutation: bit flips, byte changes, cuts, splices, inserted/deleted runs."""
    b = bytearray(data)
    if len(b) < 2:
        return bytes(b) + bytes(rng.integers(0, 256, 4).astype(np.uint8))
    kind = int(rng.integers(6))
    if kind == 0:
        for _ in range(int(rng.integers(1, 4))):
            k = int(rng.integers(len(b) * 8))
            b[k // 8] ^= 0x80 >> (k % 8)
    elif kind == 1:
        b[int(rng.integers(len(b)))] = int(rng.integers(256))
    elif kind == 2:
        b = b[:int(rng.integers(len(b) + 1))]
    elif kind == 3:
        k = int(rng.integers(len(b) + 1))
        b[k:k] = bytes(rng.integers(0, 256, int(rng.integers(1, 8))).astype(np.uint8))
    elif kind == 4:
        k = int(rng.integers(len(b) + 1))
        del b[k:k + int(rng.integers(1, 8))]
    else:
        k = int(rng.integers(4, max(5, len(b))))
        b[k:k] = b"\x00\x00\x01" + bytes([int(rng.choice([0xB1, 0xBB, 0xBA, 0x03, 0x01]))])
    return bytes(b)


def mutate_and_read(data: bytes, rng: np.random.Generator) -> str:
    """Read one mutation of ``data``: 'ok' or the mpeg4fa error class name; other exceptions propagate."""
    m = mutate(data, rng)
    try:
        read_fba(m, range_check=str(rng.choice(["default", "lenient"])))
    except Mpeg4faError as exc:
        return type(exc).__name__
    return "ok"
