"""An independent writer of FBA bitstreams for the D15 conformance cases (MPEG4-FBA.md §7, DECISIONS.md D15).

It follows §7 literally, bit by bit, with strings of '0'/'1' and straight loops, and imports nothing from
mpeg4fa (the QP and default-bound columns are read from the spec CSV beside the package).  Planes are given
as quantiser *levels*; the cases state the values a decoder must output (level × QP × fap_quant) by hand.
"""

from __future__ import annotations

import csv
from pathlib import Path

TOP, Q1, HALF, Q3, MAX_FREQUENCY = 65535, 16384, 32768, 49152, 16383
START, PLANE, END = 0x000001BA, 0x000001BB, 0x000001B1
GROUPS = [(1, 2), (3, 18), (19, 30), (31, 38), (39, 42), (43, 47), (48, 50), (51, 60), (61, 64), (65, 68)]
_CSV = Path(__file__).resolve().parent.parent / "mpeg4fa" / "spec" / "data" / "faps.csv"


def _spec() -> dict[int, dict[str, int]]:
    out = {}
    with open(_CSV, encoding="utf-8") as f:
        for r in csv.DictReader(f):
            if r["max_intra"]:
                out[int(r["fap_id"])] = {"qp": int(r["quant_step"]), "i": int(r["max_intra"]),
                                         "p": int(r["max_inter"])}
    return out


SPEC = _spec()


def qp(f: int) -> int:
    return SPEC[f]["qp"]


def bits(v: int, n: int) -> str:
    return format(v, f"0{n}b") if n else ""


def default_bound(f: int, fq: int, kind: str) -> int:
    """§7.6: ⌈B/60⌉·60, divided by fap_quant when it is not 0."""
    b = -(-SPEC[f][kind] // 60) * 60
    return b // fq if fq else b


class Arith:
    """One segment: H.263-style arithmetic encoder, 16-bit registers, a 1 stuffed after 22 zeros (§7.7)."""

    def __init__(self) -> None:
        self.low, self.high, self.opp, self.zeros = 0, TOP, 0, 0
        self.out: list[str] = []

    def _put(self, b: int) -> None:
        self.out.append(str(b))
        self.zeros = 0 if b else self.zeros + 1
        if self.zeros == 22:
            self.out.append("1")
            self.zeros = 0

    def _follow(self, b: int) -> None:
        self._put(b)
        for _ in range(self.opp):
            self._put(1 - b)
        self.opp = 0

    def symbol(self, c_s: int, c_s1: int, total: int) -> None:
        rng = self.high - self.low + 1
        self.high = self.low + rng * c_s // total - 1
        self.low = self.low + rng * c_s1 // total
        while True:
            if self.high < HALF:
                self._follow(0)
            elif self.low >= HALF:
                self._follow(1)
                self.low -= HALF
                self.high -= HALF
            elif self.low >= Q1 and self.high < Q3:
                self.opp += 1
                self.low -= Q1
                self.high -= Q1
            else:
                break
            self.low = 2 * self.low
            self.high = 2 * self.high + 1

    def flush(self) -> str:
        self.opp += 1
        self._follow(0 if self.low < Q1 else 1)
        return "".join(self.out)


def uniform(seg: Arith, s: int, n: int) -> None:
    """Symbol s of a fresh uniform model of n symbols: c[j] = n - j."""
    assert 0 <= s < n, (s, n)
    seg.symbol(n - s, n - s - 1, n)


def adaptive(seg: Arith, s: int, freq: list[int]) -> None:
    """Symbol s of an adaptive model (frequencies, symbol order), then its update (§7.7)."""
    assert 0 <= s < len(freq), (s, len(freq))
    seg.symbol(sum(freq[s:]), sum(freq[s + 1:]), sum(freq))
    if sum(freq) == MAX_FREQUENCY:
        freq[:] = [(x + 1) // 2 for x in freq]
    freq[s] += 1


class Writer:
    """Plane-by-plane writer keeping the decoder's model state (D15)."""

    def __init__(self, start: int = START) -> None:
        self.b = bits(start, 32)
        self.fq = 0
        self.mask: list[int] = []
        self.pmin: dict[int, int] = {}
        self.models: dict = {}

    def plane_start(self, code: int = PLANE) -> None:
        self.b += "1" * (-len(self.b) % 8) + bits(code, 32)

    def _header(self, intra: bool, skip: int, rate, pm: int = 1, time_code=None) -> None:
        self.b += ("1" if intra else "0") + bits(pm, 2)
        if intra:
            self.b += ("1" + bits(rate[0], 8) + bits(rate[1], 4) + bits(rate[2], 1)) if rate else "0"
            self.b += ("1" + bits(time_code[0], 5) + bits(time_code[1], 6) + "1" + bits(time_code[2], 6)) \
                if time_code else "0"
        if skip:
            self.b += "1"
            while skip >= 15:
                self.b += "1111"
                skip -= 15
            self.b += bits(skip, 4)
        else:
            self.b += "0"

    def intra(self, fq: int, low: dict[int, int], *, vis=None, expr=None, rate=(25, 0, 0), skip: int = 0,
              types: dict[int, int] | None = None, new_max: dict[int, int] | None = None,
              new_min: dict[int, int] | None = None, coding_type: int = 0, pm: int = 1, time_code=None,
              alphabet: dict[int, int] | None = None) -> None:
        """An intra plane: ``low`` FAP -> level (q); vis = (s1, s2, blend level, def); expr = (e1, i1 level,
        e2, i2 level, init_face, def); types: group index (0..9) -> fap_mask_type (default 3 when the whole
        group is present, else 1); new_max/new_min: FAP -> m (5 bits) for the masked FAPs; alphabet: FAP ->
        the ± intra bound a decoder still has in force (D15 ``alphabet_defaults="once"``) instead of the
        default for ``fq``."""
        self._header(True, skip, rate, pm, time_code)
        if pm & 2:
            return
        self.b += bits(fq, 5)
        present = set(low) | ({1} if vis else set()) | ({2} if expr else set())
        for g, (a, z) in enumerate(GROUPS):
            members = [f in present for f in range(a, z + 1)]
            t = (types or {}).get(g, 3 if all(members) else (1 if any(members) else 0))
            self.b += "1" + bits(t, 2)
            if t in (1, 2):
                self.b += "".join("1" if m else "0" for m in members)
        self.b += "0" + str(coding_type)
        if coding_type:
            return
        self.b += ("1" if new_max else "0") + ("1" if new_min else "0") + "00"
        imax = {f: (alphabet or {}).get(f, default_bound(f, fq, "i")) for f in low}
        imin = {f: -imax[f] for f in low}
        for table, sign, dst in ((new_max, 1, imax), (new_min, -1, imin)):
            if not table:
                continue
            count = 0
            for f in range(3, 69):
                if any(f == a for a, _ in GROUPS):
                    count = 0
                if count % 4 == 0:
                    self.b += "1"
                count += 1
                if f in low:
                    self.b += bits(table[f], 5)
                    dst[f] = sign * ((table[f] * 60) // fq if fq else table[f] * 60)
        self.fq = fq
        hb = (63 + fq // 2) // fq if fq else 63
        if vis:
            seg = Arith()
            uniform(seg, vis[0], 15)
            uniform(seg, vis[1], 15)
            uniform(seg, vis[2], hb + 1)
            self.b += seg.flush() + str(vis[3])
        if expr:
            seg = Arith()
            uniform(seg, expr[0], 7)
            uniform(seg, expr[1], hb + 1)
            uniform(seg, expr[2], 7)
            uniform(seg, expr[3], hb + 1)
            self.b += seg.flush() + str(expr[4]) + str(expr[5])
        if low:
            seg = Arith()
            for f in sorted(low):
                uniform(seg, low[f] - imin[f], imax[f] - imin[f] + 1)
            self.b += seg.flush()
        self.mask = sorted(low)
        self.vis, self.expr = bool(vis), bool(expr)
        self.pmin = {f: -default_bound(f, fq, "p") for f in low}
        self.models = {f: [1] * (2 * default_bound(f, fq, "p") + 1) for f in low}
        self.models["vis"] = [[1] * 29, [1] * 29, [1] * (2 * hb + 1)]
        self.models["expr"] = [[1] * 13, [1] * (2 * hb + 1), [1] * 13, [1] * (2 * hb + 1)]
        self.hb = hb

    def inter(self, diff: dict[int, int], *, vis=None, expr=None, skip: int = 0) -> None:
        """An inter plane: ``diff`` FAP -> level difference, for every FAP of the mask in force; vis/expr as
        differences (d s1, d s2, d blend level, def) / (d e1, d i1, d e2, d i2, init_face, def)."""
        self._header(False, skip, None)
        if self.vis:
            seg = Arith()
            m = self.models["vis"]
            for k, off in enumerate((14, 14, self.hb)):
                adaptive(seg, vis[k] + off, m[k])
            self.b += seg.flush() + str(vis[3])
        if self.expr:
            seg = Arith()
            m = self.models["expr"]
            for k, off in enumerate((6, self.hb, 6, self.hb)):
                adaptive(seg, expr[k] + off, m[k])
            self.b += seg.flush() + str(expr[4]) + str(expr[5])
        if self.mask:
            seg = Arith()
            for f in self.mask:
                adaptive(seg, diff[f] - self.pmin[f], self.models[f])
            self.b += seg.flush()

    def end(self, code: int = END) -> bytes:
        b = self.b + "1" * (-len(self.b) % 8) + bits(code, 32)
        return int(b, 2).to_bytes(len(b) // 8, "big")

    def raw(self) -> str:
        return self.b
