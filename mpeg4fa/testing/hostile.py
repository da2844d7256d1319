"""Hostile-input fuzzing across the readers (issue #29; tests/test_hostile.py runs it briefly,
benchmarks/fuzz_hostile.py at length).

Three generator classes, each yielding ``(label, data)`` inputs for one *reader*:

- **long tokens** (:func:`long_tokens`): digit runs, almost-numbers and long names of up to 10⁵ characters in
  every numeric position of a scene (SF/MF fields, bracketed bulk arrays, SFImage) and of a .fap file (header
  version, frame rate, frame count, mask and value tokens) — the inputs that made backtracking regexes
  quadratic and ``int()`` raise;
- **amplification** (:func:`amplifications`): small inputs that claim a lot — USE doubling over a Coordinate,
  PROTO doubling, tables with many interval borders, 10⁶-token mask and value lines, blank-line floods, lines
  beyond ``MAX_LINE``, more records than the budget;
- **mutations** (:func:`mutations`): the scene and .fap fuzzers' own mutators, plus long-token insertion.

The *readers*: ``scene`` (parse, then build the face model and decode one frame when there is a Face),
``fap`` (:func:`~mpeg4fa.fap.parse_fap` on bytes), ``fap-pipe`` (:func:`~mpeg4fa.fap.iter_fap` on an
unseekable stream) and ``fba`` (:func:`~mpeg4fa.fba.read_fba` on bytes: runs of one byte, skip-chunk floods,
many planes, and the bitstream fuzzer's mutations).  :func:`run_one` classifies an input: ``ok``, the
Mpeg4faError class (with the limit named for a LimitError), or a *finding*: a foreign exception, a warning
escaping the library (warnings are errors during the run), or an input taking more than ``slow_s`` seconds
of CPU time per MB.  Everything runs under a reduced memory budget (:data:`FUZZ_BUDGET`) so that
amplification is refused quickly.

Throughput (issue #29: >= 1M inputs per reader): the amplification generator has a finite set of inputs, each
costly; a long run takes each of them once (:func:`amplification_sweep`, ``run(sweep=True)``) and then draws
only long tokens and mutations.  The loop sets the warning filter and the memory budget once, and times each
input with the wall clock, measuring CPU time again only for an input over the limit.
"""

from __future__ import annotations

import io
import random
import re
import resource
import time
import traceback
import warnings
from typing import IO, Any, cast
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from ..errors import LimitError, Mpeg4faError
from ..limits import Limits, limits_override

#: memory budget for fuzzing (bytes): amplification beyond it must be refused with a LimitError
FUZZ_BUDGET = 64 << 20
FUZZ_LIMITS = Limits(max_depth=64, max_nodes=20_000, max_expanded_nodes=200_000, max_bytes=64 << 20,
                     memory_budget=FUZZ_BUDGET)
READERS = ("scene", "fap", "fap-pipe", "fba")

_H = "#VRML V2.0 utf8\n"
_MASK3 = "0 0 1" + " 0" * 65


# ------------------------------------------------------------------------------------------- long tokens

def _token(rng: random.Random, n: int) -> str:
    """A hostile token of about ``n`` characters (only the one drawn is built)."""
    return _TOKENS[rng.randrange(len(_TOKENS))](n)


_TOKENS = [
    lambda n: "9" * n, lambda n: "9" * n + "x", lambda n: "9" * n + ".", lambda n: "9" * n + ".5",
    lambda n: "-" + "9" * n, lambda n: "+" + "9" * n + "e", lambda n: "1." + "9" * n + "e+",
    lambda n: "." + "9" * n + "-", lambda n: "0x" + "f" * n, lambda n: "0x" + "f" * n + "g", lambda n: "1e" + "9" * n,
    lambda n: "0." + "0" * n + "1", lambda n: "9" * n + "e" + "9" * n, lambda n: "1" * n + "..", lambda n: "a" * n,
    lambda n: "1" + "a" * n, lambda n: "-" * n, lambda n: "." * n, lambda n: "1e-" + "9" * n,
    lambda n: "nan" + "9" * n, lambda n: "0" * n + "1", lambda n: "١" * n]


_SCENE_SLOTS = [
    "Transform {{ scale {t} 1 1 }}", "Transform {{ translation 0 {t} 0 }}", "Coordinate {{ point [ 0 0 {t} ] }}",
    "Coordinate {{ point [ {t} ] }}", "Coordinate {{ point [ 0 0 0, 1 1 {t} # c\n ] }}",
    "IndexedFaceSet {{ coordIndex [ 0 {t} ] }}", "Switch {{ whichChoice {t} }}", "PixelTexture {{ image {t} 1 1 0 }}",
    "PixelTexture {{ image 1 1 1 {t} }}", "DEF {t} Group {{ }}", "WorldInfo {{ title \"{t}\" }}",
    "Group {{ }} # {t}\n", "FaceDefTables {{ fapID {t} }}", "FAP {{ open_jaw {t} }}", "Material {{ shininess {t} }}",
    "TimeSensor {{ cycleInterval {t} }}", "Group {{ children [ {t} ] }}"]

_FAP_SLOTS = [
    "{t} x 25 1\n" + _MASK3 + "\n0 5\n", "2.1 x {t} 1\n" + _MASK3 + "\n0 5\n", "2.1 x 25 {t}\n" + _MASK3 + "\n0 5\n",
    "2.1 {t} 25 1\n" + _MASK3 + "\n0 5\n", "2.1 x 25 1\n" + _MASK3 + "\n{t} 5\n", "2.1 x 25 1\n" + _MASK3 + "\n0 {t}\n",
    "2.1 x 25 1\n{t}" + _MASK3[1:] + "\n0 5\n", "2.1 x 25 1\n" + _MASK3 + " {t}\n0 5\n",
    "2.1 x 25 2\n" + _MASK3 + "\n0 5\n" + _MASK3 + "\n1 {t} \n", "2.1 x 25 1\n# {t}\n" + _MASK3 + "\n0 5\n",
    "2.1 x 25 1\n1" + " 0" * 67 + "\n0 1 2 {t} 0\n"]


def long_tokens(rng: random.Random, reader: str, max_len: int = 100_000) -> tuple[str, bytes | str]:
    """One long-token input for ``reader``."""
    n = int(10 ** rng.uniform(2, np.log10(max_len)))
    t = _token(rng, n)
    if reader == "scene":
        return f"long-token/scene/{len(t)}", _H + rng.choice(_SCENE_SLOTS).format(t=t)
    if reader == "fba":
        seed = rng.choice(_fba_seeds())
        i = rng.randrange(len(seed) + 1)
        run = bytes([rng.choice([0x00, 0xFF, 0x55, 0x01, 0xB1])]) * n
        return f"long-token/fba/{n}", seed[:i] + run + seed[i:]
    return f"long-token/fap/{len(t)}", rng.choice(_FAP_SLOTS).format(t=t).encode("utf-8")


# ----------------------------------------------------------------------------------------- amplification

def _coordinate(n: int) -> str:
    return "Coordinate { point [ " + " ".join(f"{i % 7} {i % 5} {i % 3}" for i in range(n)) + " ] }"


def use_bomb(levels: int, points: int) -> str:
    """A Face whose faceSceneGraph doubles one IndexedFaceSet ``levels`` times (2**(levels+1) - 1 instances)."""
    lines = [_H, "Face { fdp FDP { faceSceneGraph [",
             f"DEF L0 Transform {{ children [ Shape {{ geometry IndexedFaceSet {{ coord {_coordinate(points)} "
             f"coordIndex [ 0 1 2 -1 ] }} }} ] }}"]
    lines += [f"DEF L{k} Transform {{ children [ USE L{k - 1} USE L{k - 1} ] }}" for k in range(1, levels + 1)]
    return "\n".join(lines) + "\n] } }\n"


def proto_bomb(levels: int, points: int) -> str:
    """PROTO doubling: P_k's body holds two P_(k-1) instances over one Coordinate."""
    out = [_H, f"PROTO P0 [ ] {{ Shape {{ geometry IndexedFaceSet {{ coord {_coordinate(points)} "
               f"coordIndex [ 0 1 2 -1 ] }} }} }}"]
    out += [f"PROTO P{k} [ ] {{ Group {{ children [ P{k - 1} {{ }} P{k - 1} {{ }} ] }} }}"
            for k in range(1, levels + 1)]
    out.append(f"Face {{ fdp FDP {{ faceSceneGraph [ P{levels} {{ }} ] }} }}")
    return "\n".join(out) + "\n"


def border_bomb(tables: int, borders: int) -> str:
    """``tables`` FaceDefTables, each one FaceDefMesh of ``borders`` interval borders over one vertex."""
    b = " ".join(str(i - borders // 2) for i in range(borders))
    d = " ".join("0 1 0" for _ in range(borders - 1))
    t = [f"FaceDefTables {{ fapID {3 + k} faceDefMesh [ FaceDefMesh {{ faceSceneGraphNode USE S "
         f"intervalBorders [ {b} ] coordIndex [ 0 ] displacements [ {d} ] }} ] }}" for k in range(tables)]
    return (_H + "Face { fdp FDP { faceSceneGraph [ Shape { geometry DEF S IndexedFaceSet { coord "
            + _coordinate(3) + " coordIndex [ 0 1 2 -1 ] } } ]\n faceDefTables [ " + "\n".join(t) + " ] } }\n")


def amplifications(rng: random.Random, reader: str) -> tuple[str, bytes | str]:
    """One amplification input for ``reader``."""
    if reader == "scene":
        k = rng.randrange(4)
        if k == 0:
            lv, n = rng.randint(4, 22), rng.choice([3, 50, 500, 2000])
            return f"amplify/use-bomb/{lv}x{n}", use_bomb(lv, n)
        if k == 1:
            lv, n = rng.randint(4, 22), rng.choice([3, 50, 500])
            return f"amplify/proto-bomb/{lv}x{n}", proto_bomb(lv, n)
        if k == 2:
            t, b = rng.randint(1, 10), rng.choice([2, 100, 5000, 50_000])
            return f"amplify/borders/{t}x{b}", border_bomb(t, b)
        n = rng.choice([10, 1000, 100_000])
        return f"amplify/deep-mf/{n}", _H + "Group { children [ " + "Group { } " * n + "] }"
    if reader == "fba":
        k, n = rng.randrange(3), rng.choice(_FBA_AMP_N)
        return _fba_amp(k, n)
    k = rng.randrange(6)
    n = rng.choice(_FAP_AMP_N[k])
    return _fap_amp(k, n, rng.choice(_BLANKS) if k == 2 else b"\n")


_FAP_AMP_N = ([69, 1000, 10 ** 5, 2 * 10 ** 6], [100, 10 ** 5, 2 * 10 ** 6], [10 ** 4, 10 ** 6, 4 * 10 ** 6],
              [1 << 20, (1 << 24) + 10], [10, 1000, 200_000], [10, 10 ** 4, 10 ** 6])
_BLANKS = [b"\n", b"\r\n", b" \n", b"#\n"]


def _fap_amp(k: int, n: int, blank: bytes = b"\n") -> tuple[str, bytes]:
    """.fap amplification ``k`` of size ``n`` (``blank``: the line of the blank-line flood)."""
    if k == 0:
        return f"amplify/mask-line/{n}", ("2.1 x 25 1\n" + "0 " * n + "\n0\n").encode()
    if k == 1:
        return f"amplify/value-line/{n}", ("2.1 x 25 1\n" + _MASK3 + "\n0" + " 1" * n + "\n").encode()
    if k == 2:
        return f"amplify/blank-lines/{n}", b"2.1 x 25 1\n" + blank * n
    if k == 3:
        return f"amplify/long-line/{n}", b"2.1 x 25 1\n#" + b"c" * n + b"\n" + _MASK3.encode() + b"\n0 5\n"
    if k == 4:
        rec = ("1" + " 0" * 67 + "\n{f} 0\n")
        return f"amplify/records/{n}", ("2.1 x 25 1\n" + "".join(rec.format(f=f) for f in range(n))).encode()
    return f"amplify/header-name/{n}", ("2.1 " + "n " * n + "25 1\n" + _MASK3 + "\n0 5\n").encode()


_FBA_AMP_N = (10, 10 ** 3, 10 ** 5)


def _fba_amp(k: int, n: int) -> tuple[str, bytes]:
    """FBA amplification ``k`` of size ``n``: a skip-chunk flood (n bytes of 15-chunks in one plane header),
    1, 10 or 100 copies of a 12-plane stream, or n zero bytes after the start code (start-code emulation)."""
    start = b"\x00\x00\x01\xba"
    end = b"\x00\x00\x01\xb1"
    if k == 0:
        # is_intra 1, mask 01, is_frame_rate 0, is_time_code 0, skip_frames 1 (6 bits: 101001), then 1-bits
        return f"amplify/fba-skip-flood/{n}", start + bytes([0b10100111]) + b"\xff" * n + end
    if k == 1:
        seed = _fba_seeds()[0]
        copies = {10: 1, 1000: 10}.get(n, 100)          # 12 planes each (~0.3 ms of pure-Python decode a plane)
        return f"amplify/fba-planes/{copies}", seed[:-4] + (b"\x00\x00\x01\xbb" + seed[4:-4]) * copies + end
    return f"amplify/fba-zeros/{n}", start + b"\x00" * n + end


def amplification_sweep(reader: str) -> Iterator[tuple[str, bytes | str]]:
    """Every distinct input of :func:`amplifications` for ``reader`` once (the generator's finite set)."""
    if reader == "scene":
        for lv in range(4, 23):
            for n in (3, 50, 500, 2000):
                yield f"amplify/use-bomb/{lv}x{n}", use_bomb(lv, n)
            for n in (3, 50, 500):
                yield f"amplify/proto-bomb/{lv}x{n}", proto_bomb(lv, n)
        for tb in range(1, 11):
            for b in (2, 100, 5000, 50_000):
                yield f"amplify/borders/{tb}x{b}", border_bomb(tb, b)
        for n in (10, 1000, 100_000):
            yield f"amplify/deep-mf/{n}", _H + "Group { children [ " + "Group { } " * n + "] }"
        return
    if reader == "fba":
        for k in range(3):
            for n in _FBA_AMP_N:
                yield _fba_amp(k, n)
        return
    for k, sizes in enumerate(_FAP_AMP_N):
        for n in sizes:
            for blank in (_BLANKS if k == 2 else [b"\n"]):
                yield _fap_amp(k, n, blank)


# ------------------------------------------------------------------------------------------------ mutations

def mutations(rng: random.Random, reader: str) -> tuple[str, bytes | str]:
    """One mutated input: the project's scene/.fap mutators, sometimes with a long token spliced in."""
    text: bytes | str
    if reader == "scene":
        from . import fuzz_scene as sf

        text = sf.mutate(rng.choice(_scene_seeds()), rng)
    elif reader == "fba":
        from . import fuzz_fba as bf

        if _NP.get("rng") is not rng:             # one numpy generator per random.Random, seeded from it
            _NP["rng"], _NP["np"] = rng, np.random.default_rng(rng.getrandbits(32))
        nrng = _NP["np"]
        text = bf.mutate(rng.choice(_fba_seeds()), nrng)
        if rng.random() < 0.3:
            text = bf.mutate(text, nrng)
        return "mutation/" + reader, text
    else:
        from . import fuzz_fap as ff

        text = ff.mutate(rng, rng.choice(_fap_seeds(rng)))
    if rng.random() < 0.2:
        tok = _token(rng, int(10 ** rng.uniform(2, 4.5)))
        if isinstance(text, bytes):
            i = rng.randrange(len(text) + 1)
            text = text[:i] + tok.encode() + text[i:]
        else:
            i = rng.randrange(len(text) + 1)
            text = text[:i] + tok + text[i:]
    return "mutation/" + reader, text


_SEEDS: dict[str, list] = {}
_NP: dict[str, Any] = {}


def _scene_seeds() -> list[str]:
    if "scene" not in _SEEDS:
        from . import fuzz_scene as sf

        _SEEDS["scene"] = sf.seeds() + [use_bomb(3, 5), proto_bomb(3, 5), border_bomb(2, 5)]
    return _SEEDS["scene"]


def _fap_seeds(rng: random.Random) -> list[str]:
    if "fap" not in _SEEDS:
        from . import fuzz_fap as ff

        _SEEDS["fap"] = ff.seeds(random.Random(0))
    return _SEEDS["fap"]


def _fba_seeds() -> list[bytes]:
    if "fba" not in _SEEDS:
        from . import fuzz_fba as bf

        _SEEDS["fba"] = bf.seeds()
    return _SEEDS["fba"]


GENERATORS = {"long-token": long_tokens, "amplify": amplifications, "mutation": mutations}


# ---------------------------------------------------------------------------------------------- readers

class Pipe(io.RawIOBase):
    """An unseekable binary stream over bytes (what ``<(cat x.fap)`` gives)."""

    def __init__(self, data: bytes) -> None:
        self._b = io.BytesIO(data)

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def readinto(self, b) -> int:
        return self._b.readinto(b)


def _read_scene(data: bytes | str) -> None:
    from ..animate.decoder import decode
    from ..model.facemodel import FaceModel
    from ..scene import parse

    scene = parse(data, "fuzz.wrl", limits=FUZZ_LIMITS)
    if not any(r.type == "Face" for r in scene.roots):
        return
    model = FaceModel.from_scene(scene, limits=FUZZ_LIMITS)
    from ..fap import FapStream

    mask = np.zeros((2, 68), bool)
    mask[:, 2:] = True
    vals = np.full((2, 68), 100.0, np.float32)
    st = FapStream(fps=25.0, frame_numbers=np.arange(2), mask=mask, values=vals,
                   viseme=np.zeros((2, 4), np.int16), expression=np.zeros((2, 6), np.int16))
    decode(model, st, range_check="lenient")


def _read_fap(data: bytes | str) -> None:
    from ..fap import parse_fap

    parse_fap(data, "fuzz.fap", limits=FUZZ_LIMITS)


def _read_fap_pipe(data: bytes | str) -> None:
    from ..fap import iter_fap

    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    for _ in iter_fap(cast(IO[bytes], Pipe(raw)), chunk=1024):   # a RawIOBase, as a pipe's file object is
        pass


def _read_fba(data: bytes | str) -> None:
    from ..fba import read_fba

    read_fba(data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data, range_check="lenient")


_READ = {"scene": _read_scene, "fap": _read_fap, "fap-pipe": _read_fap_pipe, "fba": _read_fba}
_LIMIT_RE = re.compile(r"(max_\w+|memory budget|MAX_LINE|limited to \d+ characters|longer than \d+)")


def run_one(reader: str, data: bytes | str, slow_s: float = 2.0) -> tuple[str, str | None]:
    """(outcome class, finding report or None) of one input through ``reader``."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with limits_override(memory_budget=FUZZ_BUDGET):
            return _classify(reader, data, slow_s)


def _outcome(reader: str, data: bytes | str) -> tuple[str, str | None]:
    try:
        _READ[reader](data)
        return "ok", None
    except LimitError as e:
        m = _LIMIT_RE.search(e.msg)
        return f"LimitError[{m.group(1) if m else '?'}]", None
    except Mpeg4faError as e:
        return type(e).__name__, None
    except Exception as e:  # noqa: BLE001 - the findings
        return (f"FOREIGN {type(e).__name__}",
                f"{type(e).__name__}: {str(e)[:300]}\n{traceback.format_exc(limit=-4)}")


def _classify(reader: str, data: bytes | str, slow_s: float) -> tuple[str, str | None]:
    """run_one inside the caller's warning filter and budget.  The wall clock (no system call) screens for a
    stall; an input over the limit is read again under CPU time, which decides (a stall is work, not the load
    of a shared machine)."""
    t0 = time.perf_counter()
    outcome, finding = _outcome(reader, data)
    limit = slow_s * max(1.0, len(data) / 1e6)          # linear work is allowed: slow_s per MB
    if finding is None and time.perf_counter() - t0 > limit:
        c0 = time.process_time()
        _outcome(reader, data)
        dt = time.process_time() - c0
        if dt > limit:
            outcome, finding = "SLOW", f"{dt:.2f} s for {len(data)} characters (limit {limit:.1f} s)"
    return outcome, finding


@dataclass
class Report:
    """Counts per reader and generator, the outcome classes, the findings (first few kept) and peak RSS."""

    inputs: Counter = field(default_factory=Counter)
    classes: Counter = field(default_factory=Counter)
    findings: list[tuple[str, str, str]] = field(default_factory=list)
    n_findings: int = 0
    seconds: float = 0.0

    @property
    def peak_rss(self) -> int:
        """Peak resident set size of this process (bytes)."""
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

    def text(self) -> str:
        lines = [f"{sum(self.inputs.values())} inputs in {self.seconds:.1f} s; peak RSS "
                 f"{self.peak_rss / 2 ** 20:.0f} MiB (fuzz budget {FUZZ_BUDGET >> 20} MiB); "
                 f"{self.n_findings} findings"]
        for r in READERS:
            per = {g: self.inputs[(r, g)] for g in GENERATORS if self.inputs[(r, g)]}
            if per:
                lines.append(f"  {r:9s} {sum(per.values()):8d} inputs  " + "  ".join(f"{g} {n}" for g, n in per.items()))
        lines.append("  outcome classes: " + ", ".join(f"{c} {n}" for c, n in self.classes.most_common()))
        for label, data, rep in self.findings[:5]:
            lines.append(f"--- {label}: {rep}\n    input: {data[:300]!r}")
        return "\n".join(lines)


def run(n: int | None = None, seconds: float | None = None, seed: int = 0, readers=READERS,
        weights: tuple[float, float, float] = (0.2, 0.05, 0.75), slow_s: float = 2.0, sweep: bool = False) -> Report:
    """Fuzz ``readers`` in turn until ``n`` inputs per reader or ``seconds`` have passed.  ``sweep``: first
    every amplification input once per reader (:func:`amplification_sweep`), then long tokens and mutations
    only (the long run's mode: amplification inputs are few and each costs ~10-100 ms)."""
    rng = random.Random(seed)
    rep = Report()
    t0 = time.perf_counter()
    gens = list(GENERATORS)
    i = 0

    def one(reader: str, g: str, label: str, data: bytes | str) -> None:
        outcome, finding = _classify(reader, data, slow_s)
        rep.inputs[(reader, g)] += 1
        rep.classes[outcome] += 1
        if finding is not None:
            rep.n_findings += 1
            if len(rep.findings) < 50:
                rep.findings.append((f"{reader} {label}", data if isinstance(data, str) else data.decode("latin-1"),
                                     finding))

    def done() -> bool:
        if n is not None and min(sum(rep.inputs[(r, g)] for g in gens) for r in readers) >= n:
            return True
        return seconds is not None and time.perf_counter() - t0 > seconds

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with limits_override(memory_budget=FUZZ_BUDGET):
            if sweep:
                weights = (weights[0], 0.0, weights[2])
                pending = [(r, amplification_sweep(r)) for r in readers]
                while pending and not (seconds is not None and time.perf_counter() - t0 > seconds):
                    reader, it = pending.pop(0)       # the readers in turn
                    item = next(it, None)
                    if item is not None:
                        one(reader, "amplify", *item)
                        pending.append((reader, it))
            while not done():
                reader = readers[i % len(readers)]
                i += 1
                g = rng.choices(gens, weights)[0]
                label, data = GENERATORS[g](rng, reader)
                one(reader, g, label, data)
    rep.seconds = time.perf_counter() - t0
    return rep


def inputs_of(generator: str, reader: str, count: int, seed: int = 0) -> Iterator[tuple[str, bytes | str]]:
    """``count`` inputs of one generator (for tests)."""
    rng = random.Random(seed)
    for _ in range(count):
        yield GENERATORS[generator](rng, reader)
