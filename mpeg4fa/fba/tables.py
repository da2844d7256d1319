"""Constants and alphabets of the FBA bitstream (MPEG4-FBA.md §7.1, §7.5, §7.6, §7.7; DECISIONS.md D15).

All per-FAP tables are (69,) int64 arrays indexed by FAP number (entries 0..2 unused for the low-level
tables), read from ``mpeg4fa/spec/data/faps.csv`` (columns ``quant_step``, ``min_intra``/``max_intra``,
``min_inter``/``max_inter``) and ``fap_groups.csv``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .. import spec

# ---------------------------------------------------------------------------------- start codes (§7.1)
OBJECT_START = 0x000001BA
PLANE_START = 0x000001BB
END_CODE = 0x000001B1
LEGACY_OBJECT_START = 0x00000101
LEGACY_PLANE_START = 0x00000103

# ------------------------------------------------------------------------------ arithmetic coder (§7.7)
TOP = 65535
Q1 = 16384
HALF = 32768
Q3 = 49152
MAX_FREQUENCY = 16383
#: Bits the decoder moves back after each arithmetic segment (D15.9).
REWIND = 14
#: A stuffed 1 follows this many consecutive 0 bits inside an arithmetic segment (D15.9).
ZERO_RUN = 22

# ------------------------------------------------------------------------------------- alphabets (§7.6)
RANGE_DELTA = 60
#: Largest new-bound value (5 bits).
MAX_BOUND_M = 31


def _col(name: str) -> np.ndarray:
    a = np.zeros(spec.N_FAPS + 1, np.int64)
    for f in spec.faps():
        v = getattr(f, name)
        a[f.id] = abs(v) if v is not None else 0
    a.setflags(write=False)
    return a


#: QP[f] (§7.5).
QP = np.asarray(spec.FAP_QUANT_STEP, np.int64)
#: Magnitudes of the default bounds (§2.1 "default range bound" columns), before rounding up to 60.
DEFAULT_INTRA_MAX = _col("max_intra")
DEFAULT_INTRA_MIN = _col("min_intra")
DEFAULT_INTER_MAX = _col("max_inter")
DEFAULT_INTER_MIN = _col("min_inter")

#: The ten FAP groups (§7.5): (first FAP, last FAP) inclusive.
GROUPS: tuple[tuple[int, int], ...] = tuple((g.fap_ids[0], g.fap_ids[-1]) for g in spec.fap_groups())
#: FAP numbers that start a group among FAPs 3..68 (the marker-bit counter restarts there, §7.6).
GROUP_STARTS = frozenset(first for first, _ in GROUPS[1:])
LOW_FAPS = tuple(range(3, 69))

#: Initial viseme/expression intra maxima before the first intra plane (§7.6): viseme_select1,
#: viseme_select2, viseme_blend, expression_select1, intensity1, expression_select2, intensity2.
HIGH_INITIAL_MAX = (14, 14, 63, 6, 63, 6, 63)


def rounded(bound: int) -> int:
    """⌈bound/60⌉·60 (§7.6): 1080 -> 1080, 680 -> 720."""
    return -(-int(bound) // RANGE_DELTA) * RANGE_DELTA


def divide(value: int, fap_quant: int) -> int:
    """value // fap_quant for value >= 0, or value when fap_quant is 0 (§7.6)."""
    return value // fap_quant if fap_quant else value


#: The writers' default fap_quant (issue 21): a talking-head stream of ~26 lip/jaw FAPs at 25 fps codes in
#: < 2 kbit/s (1 intra plane per second); the largest reconstruction error is QP_f·16/2 units of FAP f (16 for
#: the lips, 32 MNS for the jaw, 8 for the tongue).  Quant 1 codes the same stream near-losslessly (<= QP_f/2)
#: at about 4.3 kbit/s: with fresh adaptive models at every intra plane each moving FAP then costs ~6 bits.
DEFAULT_QUANT = 16


@lru_cache(maxsize=64)
def default_bounds(fap_quant: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(intra_max, intra_min, inter_max, inter_min), each (69,) int64 in symbols (min <= 0 <= max), the
    default alphabets of every FAP for ``fap_quant`` (§7.6, D15.6).  D15 example: FAP 3, fap_quant 4 ->
    ±270; FAP 63 -> +180.  The arrays are shared (read-only): copy them to change them."""
    out = []
    for table, sign in ((DEFAULT_INTRA_MAX, 1), (DEFAULT_INTRA_MIN, -1), (DEFAULT_INTER_MAX, 1),
                        (DEFAULT_INTER_MIN, -1)):
        a = np.array([sign * divide(rounded(int(v)), fap_quant) for v in table], np.int64)
        a.setflags(write=False)
        out.append(a)
    return out[0], out[1], out[2], out[3]


def bound_from_m(m: int, fap_quant: int) -> int:
    """The magnitude of a sent bound m (5 bits): m·60 // fap_quant (§7.6)."""
    return divide(int(m) * RANGE_DELTA, fap_quant)


def high_bound(fap_quant: int) -> int:
    """The blend/intensity alphabet bound ⌊(63 + ⌊fap_quant/2⌋)/fap_quant⌋, 63 when fap_quant = 0 (§7.4)."""
    return (63 + fap_quant // 2) // fap_quant if fap_quant else 63


def step(fap: int, fap_quant: int) -> int:
    """Quantiser step of low-level FAP ``fap`` in FAP units: QP[f]·fap_quant, or 1 when fap_quant = 0
    (§7.4: with fap_quant 0 the value is the symbol itself)."""
    return int(QP[fap]) * fap_quant if fap_quant else 1


def marker_positions() -> tuple[bool, ...]:
    """For FAPs 3..68 in order: True where a marker bit precedes the FAP in the new-min/max tables (§7.6):
    at each group start and then after every 4 FAPs of the group."""
    out = []
    count = 0
    for f in LOW_FAPS:
        if f in GROUP_STARTS:
            count = 0
        out.append(count % 4 == 0)
        count += 1
    return tuple(out)


MARKERS = marker_positions()


def frame_rate_fields(fps: float) -> tuple[int, int, int] | None:
    """(frame_rate, seconds, frequency_offset) giving exactly ``fps`` (D15.7), or None."""
    for off in (0, 1):
        base = fps * 1001.0 / 1000.0 if off else fps
        sixteenths = round(base * 16)
        if 0 < sixteenths <= 255 * 16 + 15:
            fr, sec = divmod(sixteenths, 16)
            if decoded_fps(fr, sec, off) == fps:
                return fr, sec, off
    return None


def nearest_frame_rate_fields(fps: float) -> tuple[int, int, int]:
    """The (frame_rate, seconds, frequency_offset) whose rate is nearest ``fps``."""
    best = None
    for off in (0, 1):
        base = fps * 1001.0 / 1000.0 if off else fps
        sixteenths = min(max(round(base * 16), 1), 255 * 16 + 15)
        fr, sec = divmod(sixteenths, 16)
        err = abs(decoded_fps(fr, sec, off) - fps)
        if best is None or err < best[0]:
            best = (err, (fr, sec, off))
    assert best is not None
    return best[1]


def decoded_fps(frame_rate: int, seconds: int, frequency_offset: int) -> float:
    """D15.7: (frame_rate + seconds/16) × 1000/1001 (in floating point) when frequency_offset = 1."""
    fps = frame_rate + seconds / 16.0
    return fps * 1000.0 / 1001.0 if frequency_offset else fps
