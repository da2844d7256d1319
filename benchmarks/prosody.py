"""Visual prosody: statistics over generated sentences against the paper's numbers, and speed.

Run: ``.venv/bin/python benchmarks/prosody.py [--sentences 120] [--figure docs/img/prosody.png]``.
Prints the machine; for N espeak-ng sentences (in paragraphs of 8) the share of accents with ∧ / ∼ / /
(goal: the personality's 42 / 18 / 20 % within ±5 points), the phones a nod spans (goal 2–4), the share of
speech onsets after a pause with an initial movement (goal ≥ 70 %), the blink rate (goal: within the
configured 10.5–32.5/min, near 26/min), the largest head rotation (goal: within ±316200 AU and the
personality's 10°), bilabial closures with prosody on (goal 100 %); then the speed of the generator on
600 s of events (× real time, TTS excluded).  ``--figure`` draws head pitch over time with the phonemes and
events underneath (like Cosatto et al. 2003, Fig. 14).
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import platform
import random
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from mpeg4fa.prosody import apply_prosody, from_phones, generate, load_personality, utterance_prosody  # noqa: E402
from mpeg4fa.quality import lipsync_quality  # noqa: E402
from mpeg4fa.speech.say import say  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model as cpu  # noqa: E402
from _record import record  # noqa: E402

AU_PER_DEG = math.pi / 180 * 1e5
_ADJ = ["big", "purple", "open", "bright", "small", "happy", "quiet", "modern", "famous", "simple"]
_NOUN = ["map", "boat", "plum", "mobile phone", "baby", "teapot", "window", "garden", "robot", "problem"]
_VERB = ["bring", "paint", "move", "keep", "follow", "open", "repair", "imagine", "believe", "build"]
_NAME = ["Peter", "Mary", "Bob", "Pamela", "Tom", "Maria"]


def sentence(rng: random.Random) -> str:
    a, n, v, m = rng.choice(_ADJ), rng.choice(_NOUN), rng.choice(_VERB), rng.choice(_NAME)
    n2, a2 = rng.choice(_NOUN), rng.choice(_ADJ)
    return rng.choice([f"The {a} {n} can {v} the {n2}.", f"Did {m} {v} the {a} {n}?",
                       f"{m}, please {v} my {a} {n}.", f"Maybe the {n} will {v} a {a2} {n2}, or not.",
                       f"Why would anybody {v} a {a} {n}?", f"We {v} the {n} every morning."])


def statistics(n_sentences: int, seed: int = 22) -> dict:
    rng = random.Random(seed)
    prims: list[str] = []
    spans: list[int] = []
    onsets = inits = blinks = planned = sp_blinks = reps = pairs = brow_acc = 0
    minutes = sp_minutes = 0.0
    head_max = 0.0
    closed = closures = 0
    axes: list[str] = []
    made = 0
    while made < n_sentences:
        k = min(8, n_sentences - made)
        text = " ".join(sentence(rng) for _ in range(k))
        made += k
        u = say(text)
        ev = utterance_prosody(u)
        st = copy.deepcopy(u.stream)
        pl = apply_prosody(st, ev)
        prims += pl.primitives
        reps += sum(a == b for a, b in zip(pl.primitives, pl.primitives[1:]))
        pairs += max(len(pl.primitives) - 1, 0)
        brow_acc += len(pl.brows) - len(ev.of_type("question_end"))   # one raise per question end, the rest on accents
        for m in pl.movements:
            if m.kind in ("nod", "overshoot"):
                spans.append(sum(1 for _, s, e, _ in ev.phones if min(e, m.end) - max(s, m.start) > 1e-3))
            if m.kind != "initial":
                axes.append(m.axis)
        onsets += len(pl.onsets)
        inits += len(pl.initials)
        lid = st.values[:, 18]
        blinks += int(((lid[1:] >= 600) & (lid[:-1] < 600)).sum())
        minutes += st.duration / 60
        planned += len(pl.blinks)
        sp_minutes += sum(e - s for s, e in pl.speech) / 60
        sp_blinks += sum(any(s <= b[0] + b[1] / 2 < e for s, e in pl.speech) for b in pl.blinks)
        head_max = max(head_max, float(np.abs(st.values[:, 47:50]).max()))
        q = lipsync_quality(st, u.speech.timings)["bilabial"]
        closed += q["ok"]
        closures += q["count"]
    n = len(prims)
    return {"sentences": made, "accents": n, "shares": {k: prims.count(k) / n for k in
                                                       ("nod", "overshoot", "swing", "none")},
            "spans": spans, "repeat": reps / max(pairs, 1), "brow_accent": brow_acc / n, "initial": inits / max(onsets, 1), "onsets": onsets, "blink_rate": blinks / minutes,
            "planned_rate": planned / minutes, "speech_rate": sp_blinks / sp_minutes,
            "rest_rate": (planned - sp_blinks) / max(minutes - sp_minutes, 1e-9), "speech_share": sp_minutes / minutes,
            "head_max_au": head_max, "closures": (closed, closures), "minutes": minutes,
            "axes": {a: axes.count(a) / len(axes) for a in ("x", "y", "z", "xy")}}


def speed(seconds: float = 600.0) -> tuple[float, float]:
    """(seconds of compute for plan+render of `seconds` of generated events at 25 fps, × real time)."""
    rng = np.random.default_rng(3)
    phones, vowel, words, t = [], [], [], 0.0
    while t < seconds:
        if rng.random() < 0.03:
            d = rng.uniform(0.2, 0.5)
            phones.append(("_", t, t + d, 0))
            vowel.append(False)
        else:
            d = rng.uniform(0.04, 0.16)
            v = rng.random() < 0.4
            phones.append(("a" if v else "t", t, t + d, int(v and rng.random() < 0.4)))
            vowel.append(v)
            if rng.random() < 0.3:
                words.append(t)
        t += d
    ev = from_phones(phones, vowel, words, None, t)
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        generate(ev, fps=25.0)
        best = min(best, time.perf_counter() - t0)
    return best, t / best


def figure(path: str) -> None:
    """Head pitch over time with the phonemes and prosodic events underneath (cf. the paper's Fig. 14)."""
    text = "Did Peter bring the big purple map? Maybe, but not the boat."
    u = say(text)
    ev = utterance_prosody(u)
    st = copy.deepcopy(u.stream)
    pl = apply_prosody(st, ev)
    dense, _ = generate(ev, fps=200.0)
    t = dense.times
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(12, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1.6]})
    ax.plot(t, dense.values[:, 47] / AU_PER_DEG, color="tab:blue", lw=1.8, label="head pitch (FAP 48, + down)")
    ax.plot(t, dense.values[:, 48] / AU_PER_DEG, color="tab:orange", lw=1.0, label="head yaw (FAP 49)")
    ax.plot(t, dense.values[:, 30] / 100.0, color="tab:green", lw=1.0, ls="--", label="brow raise (FAP 31 / 100 ENS)")
    ax.fill_between(t, 0, dense.values[:, 18] / 1024 * 3, color="0.6", alpha=0.35, label="blink (FAP 19, scaled)")
    sym = {"nod": "∧", "overshoot": "∼", "swing": "/", "initial": "init"}
    for m in pl.movements:
        y = min(max(dense.values[(t >= m.start) & (t <= m.end), 47].max() / AU_PER_DEG, 0) + 0.4, 5.6)
        ax.text(0.5 * (m.start + m.end), y, sym[m.kind] + ("" if m.axis == "x" else f" {m.axis}"),
                ha="center", fontsize=11, color="tab:red")
    ax.axhline(0, color="0.7", lw=0.6)
    ax.set_ylim(-3.2, 6.4)
    ax.set_ylabel("degrees")
    ax.legend(loc="lower left", fontsize=8, ncol=4)
    ax.set_title(f'mpeg4fa visual prosody: "{text}" (espeak-ng, default personality)', fontsize=10)
    for lab, s, e, stress in ev.phones:
        if lab.startswith("_"):
            ax2.axvspan(s, e, color="0.92")
            continue
        ax2.text(0.5 * (s + e), 0.15, lab, ha="center", fontsize=7, weight="bold" if stress == 1 else None)
    for e in ev.events:
        if e.type == "accent":
            ax2.plot([e.time], [0.55], marker="v", color="tab:red")
        elif e.type == "boundary":
            ax2.axvline(e.time, color="tab:purple", lw=1.2 if e.kind == "sentence" else 0.7, ls="-")
            ax2.text(e.time, 0.9, e.kind, fontsize=7, color="tab:purple", ha="left")
        elif e.type == "question_end":
            ax2.plot([e.time, e.end], [0.72, 0.72], color="tab:green", lw=3)
            ax2.text(e.time, 0.78, "question end", fontsize=7, color="tab:green")
        elif e.type == "pause":
            ax2.text(0.5 * (e.time + e.end), 0.35, "pause", fontsize=7, ha="center", color="0.4")
    ax2.set_yticks([])
    ax2.set_ylim(0, 1.05)
    ax2.set_xlabel("time (s)   ▼ pitch accent (bold phone: primary stress)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sentences", type=int, default=120)
    ap.add_argument("--figure", default=None)
    a = ap.parse_args()
    pers = load_personality()
    print(f"machine: {cpu()}, {platform.python_implementation()} {platform.python_version()}, numpy {np.__version__}")
    t0 = time.perf_counter()
    s = statistics(a.sentences)
    print(f"{s['sentences']} sentences, {s['accents']} accents, {s['minutes'] * 60:.0f} s of speech "
          f"(espeak-ng + lipsync + prosody: {time.perf_counter() - t0:.1f} s)")
    for k in ("nod", "overshoot", "swing"):
        goal = pers["accent"][k]
        got = s["shares"][k]
        print(f"  P({k:9s} | accent) {100 * got:5.1f} %   goal {100 * goal:.0f} ± 5   "
              f"{'ok' if abs(got - goal) <= 0.05 else 'MISS'}")
        record("prosody", f"share of the accents with the primitive {k}", 100 * abs(got - goal), "points from the goal", goal="<= 5",
               detail=f"{100 * got:.1f} % vs the personality's {100 * goal:.0f} %", fmt=".1f")
    print(f"  no movement        {100 * s['shares']['none']:5.1f} %")
    iid = sum(pers["accent"][k] ** 2 for k in ("nod", "overshoot", "swing")) + (
        1 - pers["accent"]["nod"] - pers["accent"]["overshoot"] - pers["accent"]["swing"]) ** 2
    print(f"  repetition         {100 * s['repeat']:.1f} % of consecutive accents share the primitive "
          f"(independent draws: {100 * iid:.1f} %)")
    record("prosody", "repetition of the primitive, over independent draws", s["repeat"] / iid, "×", goal="> 1",
           detail=f"{100 * s['repeat']:.1f} % of consecutive accents vs {100 * iid:.1f} %", fmt=".2f")
    record("prosody", "brow raises on the accents", 100 * s["brow_accent"], "%",
           goal=f"brows.accent {100 * pers['brows']['accent']:.0f} %", detail="and every question end", fmt=".0f")
    print(f"  brow raises        on {100 * s['brow_accent']:.0f} % of the accents (configured "
          f"{100 * pers['brows']['accent']:.0f} %) and at every question end")
    sp = np.array(s["spans"])
    print(f"  nod span           {sp.min()}–{sp.max()} phones (mean {sp.mean():.2f}) over {sp.size} nods   goal 2–4 "
          f"{'ok' if sp.min() >= 2 and sp.max() <= 4 else 'MISS'}")
    record("prosody", "longest nod span", float(sp.max()), "phones", goal="<= 4",
           detail=f"shortest {sp.min()}, mean {sp.mean():.2f}, over {sp.size} nods (goal 2–4)", fmt=".0f")
    print(f"  initial movement   {100 * s['initial']:.1f} % of {s['onsets']} onsets after a pause   goal ≥ 70 "
          f"{'ok' if s['initial'] >= 0.7 else 'MISS'}")
    record("prosody", "initial movement after a pause", 100 * s["initial"], "%", goal=">= 70",
           detail=f"of {s['onsets']} onsets", fmt=".0f")
    lo, hi = pers["blink"]["range_per_min"]
    print(f"  blink rate         {s['blink_rate']:.1f}/min seen in the 25 fps streams   goal {lo:g}–{hi:g} (configured 26 in speech) "
          f"{'ok' if lo <= s['blink_rate'] <= hi else 'MISS'}")
    record("prosody", "blink rate seen in the 25 fps streams", s["blink_rate"], "/min", goal=f"{lo:g}–{hi:g}",
           detail=f"{s['speech_rate']:.1f}/min in speech ({100 * s['speech_share']:.0f} % of the time), "
           f"{s['rest_rate']:.1f}/min in the pauses", summary=False, fmt=".1f")
    print(f"    planned {s['planned_rate']:.1f}/min: {s['speech_rate']:.1f}/min in speech "
          f"({100 * s['speech_share']:.0f} % of the time), {s['rest_rate']:.1f}/min in the pauses")
    print("  axes               " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in s["axes"].items()))
    print(f"  largest head FAP   {s['head_max_au']:.0f} AU = {s['head_max_au'] / AU_PER_DEG:.2f}°   goal ≤ 316200 AU, "
          f"≤ {pers['limits']['head']:g}°")
    record("prosody", "largest head rotation", s["head_max_au"], "AU", goal="<= 316200",
           detail=f"{s['head_max_au'] / AU_PER_DEG:.2f}° (limit {pers['limits']['head']:g}°)")
    c = s["closures"]
    print(f"  bilabial closures  {c[0]}/{c[1]} with prosody on   goal 100 % {'ok' if c[0] == c[1] else 'MISS'}")
    record("prosody", "bilabial closures kept with prosody on", 100 * c[0] / max(c[1], 1), "%", goal=">= 100",
           detail=f"{c[0]}/{c[1]}", fmt=".0f")
    secs, ratio = speed()
    print(f"speed: 600 s of events -> 25 fps layer in {1000 * secs:.0f} ms = {ratio:,.0f} × real time")
    record("prosody", "speed: 600 s of events -> 25 fps layer", ratio, "× real time", detail=f"{1000 * secs:.0f} ms")
    if a.figure:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            print("figure: skipped (matplotlib is not installed in this environment)")
            return
        figure(a.figure)
        print(f"figure: {a.figure}")


if __name__ == "__main__":
    main()
