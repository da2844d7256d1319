"""Lip-sync engine speed: seconds of speech turned into a FAP stream per second of compute (goal ≥ 500×
real time, excluding TTS), against a naive per-frame Python loop of the same dominance blend.

Run: ``.venv/bin/python benchmarks/lipsync.py [--fuzz SECONDS]``.  Prints the machine, the speech length,
and the ratios; then a mutation fuzz of the six timing readers (+ the engine on what parses) for
``--fuzz`` seconds (default 8): any exception other than an Mpeg4faError is a crash (goal: 0).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from mpeg4fa.speech import Timings, lipsync, load_phoneme_set  # noqa: E402
from mpeg4fa.speech.coarticulation import prepare  # noqa: E402
from mpeg4fa.speech.timings import format_plain, parse_plain  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _record import record  # noqa: E402


def generated_timings(seconds: float, seed: int = 1) -> Timings:
    """Random English-like phoneme sequence (espeak mnemonics), 40–160 ms per phoneme, pauses every ~3 s."""
    rng = np.random.default_rng(seed)
    pset = load_phoneme_set("en")
    names = sorted({n for ph in pset.phonemes.values() for n in ph.espeak if not ph.is_pause})
    labels, start, end, t = [], [], [], 0.0
    while t < seconds:
        if rng.random() < 0.03:
            labels.append("_")
            d = rng.uniform(0.15, 0.4)
        else:
            labels.append(names[rng.integers(len(names))])
            d = rng.uniform(0.04, 0.16)
        start.append(t)
        t += d
        end.append(t)
    return Timings(labels, start, end, alphabet="espeak")


def naive_blend(t: Timings, fps: float) -> np.ndarray:
    """Reference: the same Cohen–Massaro blend, one Python loop per frame and segment (no rules)."""
    pset = load_phoneme_set("en")
    seg = prepare(t, pset)
    n = int(np.ceil(seg.duration * fps))
    c = (seg.start + seg.end) / 2
    half = (seg.end - seg.start) / 2
    wb, wa = half + 0.09, half + 0.07
    out = np.zeros((n, seg.targets.shape[1]))
    for i in range(n):
        ti = i / fps
        num = np.zeros(seg.targets.shape[1])
        den = np.zeros(seg.targets.shape[1])
        for j in range(c.size):
            dt = ti - c[j]
            w = wb[j] if dt < 0 else wa[j]
            x = dt / w
            if abs(x) < 1:
                k = (1 - x * x) ** 2
                num += seg.dominance[j] * k * seg.targets[j]
                den += seg.dominance[j] * k
        out[i] = num / (den + 0.002)
    return out


def best_of(fn, repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


FUZZ_TOKENS = ["0", "0.1", "-1", "1e309", "nan", "inf", '"', '""', "[", "]", "{", "}", ",", ":", "=", ";", "#",
               "\n", "\r", "\t", " ", "p", "A:", "_", "<exists>", '"IntervalTier"', '"TextTier"', "item [1]:",
               '"type": "phoneme"', '"audio_position_ms": 5', '"VisemeId": 99', '"time": -3', "\ufeff", "é"]


def fuzz_seeds() -> list[tuple[str, str]]:
    from mpeg4fa.speech.timings import format_pho, format_plain, format_textgrid

    t = generated_timings(1.5, seed=3)
    ev = [{"type": "phoneme", "audio_position_ms": int(s * 1000), "phoneme": lab}
          for lab, s in zip(t.labels, t.start)] + [{"type": "end", "audio_position_ms": int(t.end[-1] * 1000)}]
    polly = "".join(json.dumps({"time": int(s * 1000), "type": "viseme", "value": v}) + "\n"
                    for s, v in zip(t.start, ["p", "a", "sil", "t", "u", "@"] * 50))
    azure = json.dumps([{"VisemeId": k % 22, "AudioOffset": int(s * 1e7)} for k, s in enumerate(t.start)])
    return [("plain", format_plain(t)), ("pho", format_pho(t)), ("textgrid", format_textgrid(t)),
            ("espeak", json.dumps(ev)), ("polly", polly), ("azure", azure)]


def mutate(doc: str, rng: random.Random) -> str:
    s = list(doc)
    for _ in range(rng.randint(1, 8)):
        op = rng.random()
        i = rng.randrange(len(s) + 1)
        if op < 0.4 and s:
            del s[min(i, len(s) - 1):min(i, len(s) - 1) + rng.randint(1, 6)]
        elif op < 0.8:
            s[i:i] = list(rng.choice(FUZZ_TOKENS))
        elif s:
            s[min(i, len(s) - 1)] = chr(rng.randrange(32, 127))
    return "".join(s)


def fuzz(seconds: float, seed: int = 0) -> int:
    from mpeg4fa.errors import Mpeg4faError
    from mpeg4fa.speech.timings import parse_timings

    rng = random.Random(seed)
    seeds = fuzz_seeds()
    tried = parsed = synced = 0
    crashes: list[tuple[str, str, BaseException]] = []
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fmt, doc = rng.choice(seeds)
        text = mutate(doc, rng)
        tried += 1
        try:
            t = parse_timings(text, "fuzz", format=fmt)
            parsed += 1
            if len(t) < 400:
                lipsync(t, fps=25.0)
                synced += 1
        except Mpeg4faError:
            pass
        except Exception as exc:  # noqa: BLE001 - that is what we are looking for
            crashes.append((fmt, text, exc))
    print(f"fuzz: {tried} mutated inputs in {seconds:g} s, {parsed} parsed, {synced} through the engine, "
          f"{len(crashes)} crashes")
    record("lipsync", "timing readers fuzz: crashes", len(crashes), "", goal="== 0",
           detail=f"{tried:,} inputs in {seconds:g} s")
    for fmt, text, exc in crashes[:3]:
        print(f"  crash ({fmt}): {type(exc).__name__}: {exc}\n    input: {text[:200]!r}")
    return len(crashes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fuzz", type=float, default=8.0, help="seconds of reader fuzzing (0: none)")
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, python "
          f"{platform.python_version()}, numpy {np.__version__}")
    lipsync(generated_timings(5.0))  # warm caches (phoneme set, imports)
    for seconds, fps in ((60.0, 25.0), (600.0, 25.0), (600.0, 60.0)):
        t = generated_timings(seconds)
        dt = best_of(lambda: lipsync(t, fps=fps), 3)
        print(f"lipsync {seconds:5.0f} s of speech ({len(t)} phonemes) at {fps:g} fps: {dt * 1000:7.1f} ms "
              f"= {seconds / dt:8.0f} x real time")
        record("lipsync", f"lipsync {seconds:.0f} s of speech at {fps:g} fps", seconds / dt, "× real time",
               goal=">= 500", detail=f"{dt * 1000:.0f} ms")
    t = generated_timings(20.0)
    fast = best_of(lambda: lipsync(t, fps=25.0), 5)
    slow = best_of(lambda: naive_blend(t, 25.0), 1)
    print(f"20 s at 25 fps: engine {fast * 1000:.1f} ms (all rules), naive per-frame blend loop "
          f"{slow * 1000:.1f} ms (blend only): {slow / fast:.0f}x")
    doc = format_plain(generated_timings(600.0))
    dt = best_of(lambda: parse_plain(doc, "bench"), 3)
    print(f"plain reader: {len(doc) / 1e6:.2f} MB in {dt * 1000:.1f} ms = {600.0 / dt:.0f} x real time")
    goal = 600.0 / best_of(lambda: lipsync(generated_timings(600.0), fps=25.0), 1)
    print(f"goal >= 500x real time: {'met' if goal >= 500 else 'NOT met'} ({goal:.0f}x incl. generation)")
    record("lipsync", "lip sync, 600 s at 25 fps, incl. generating the timings", goal, "× real time",
           goal=">= 500", summary=True)
    record("lipsync", "engine vs a naive per-frame blend loop (20 s)", slow / fast, "× faster")
    if args.fuzz > 0 and fuzz(args.fuzz):
        sys.exit(1)


if __name__ == "__main__":
    main()
