"""Visual prosody (issue 22): statistics over generated sentences against the paper's numbers (Cosatto et al.
2003, Table 2; Bentivoglio 1997 blink rates; shared/BRIDGES.md "Prosody numbers"), layering on lipsync,
determinism, the events file, personality errors and the CLI."""

from __future__ import annotations

import copy
import json
import math
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mpeg4fa import spec
from mpeg4fa.errors import Mpeg4faError, ParseError, ValidationError
from mpeg4fa.prosody import (Event, Prosody, apply_prosody, format_events, from_audio, from_phones, from_timings,
                             generate, load_personality, parse_events, plan, read_events, utterance_prosody,
                             write_events)
from mpeg4fa.quality import lipsync_quality
from mpeg4fa.speech import parse_timings

from _support import optional

CLI = str(Path(sys.executable).with_name("mpeg4fa"))
AU_PER_DEG = math.pi / 180 * 1e5            # AU = 1e-5 rad (D1), computed here independently

# the paper's Table 2 speaker (BRIDGES.md): P(∧ | accent) 42 %, P(∼) 18 %, P(/) 20 %
PAPER = {"nod": 0.42, "overshoot": 0.18, "swing": 0.20}

_ADJ = ["big", "purple", "open", "bright", "small", "happy", "quiet", "modern", "famous", "simple"]
_NOUN = ["map", "boat", "plum", "mobile phone", "baby", "teapot", "window", "garden", "robot", "problem"]
_VERB = ["bring", "paint", "move", "keep", "follow", "open", "repair", "imagine", "believe", "build"]
_NAME = ["Peter", "Mary", "Bob", "Pamela", "Tom", "Maria"]


def _sentence(rng: random.Random) -> str:
    a, n, v, m = rng.choice(_ADJ), rng.choice(_NOUN), rng.choice(_VERB), rng.choice(_NAME)
    n2, a2 = rng.choice(_NOUN), rng.choice(_ADJ)
    return rng.choice([
        f"The {a} {n} can {v} the {n2}.",
        f"Did {m} {v} the {a} {n}?",
        f"{m}, please {v} my {a} {n}.",
        f"Maybe the {n} will {v} a {a2} {n2}, or not.",
        f"Why would anybody {v} a {a} {n}?",
        f"We {v} the {n} every morning.",
    ])


def _espeak():
    try:
        from mpeg4fa.speech.espeak import load_library

        load_library()
    except Mpeg4faError:
        optional("espeak", "libespeak-ng not installed")


@pytest.fixture(scope="module")
def corpus():
    """120 generated sentences, spoken by espeak-ng in paragraphs of 8 (each sentence after a pause), with
    their lipsync streams, events and the streams with the prosody layer added."""
    _espeak()
    from mpeg4fa.speech.say import say

    rng = random.Random(22)
    out = []
    for _ in range(15):
        text = " ".join(_sentence(rng) for _ in range(8))
        u = say(text, fps=25.0)
        plain = u.stream
        layered = copy.deepcopy(plain)
        ev = utterance_prosody(u)
        pl = apply_prosody(layered, ev)
        out.append({"text": text, "u": u, "plain": plain, "layered": layered, "events": ev, "plan": pl})
    return out


def _phone_overlap(phones, s: float, e: float) -> int:
    """Phones (speech or pause) the interval [s, e] overlaps by more than 1 ms."""
    return sum(1 for _, ps, pe, _ in phones if min(pe, e) - max(ps, s) > 1e-3)


def test_corpus_size(corpus):
    sentences = sum(t["text"].count(".") + t["text"].count("?") for t in corpus)
    assert sentences >= 100
    assert sum(len(t["events"].of_type("accent")) for t in corpus) >= 300


def test_primitive_shares_match_the_personality(corpus):
    prims = [p for t in corpus for p in t["plan"].primitives]
    n = len(prims)
    for kind, share in PAPER.items():
        got = prims.count(kind) / n
        assert abs(got - share) <= 0.05, (kind, got, n)


def test_primitives_tend_to_repeat(corpus):
    reps = pairs = 0
    for t in corpus:
        p = t["plan"].primitives
        reps += sum(a == b for a, b in zip(p, p[1:]))
        pairs += len(p) - 1
    iid = sum(v * v for v in PAPER.values()) + (1 - sum(PAPER.values())) ** 2    # 0.289 for independent draws
    assert reps / pairs >= iid + 0.08


def test_brows_rise_on_stressed_syllables(corpus):
    raised = total = 0
    for t in corpus:
        s = t["layered"]
        for a in t["events"].of_type("accent"):
            total += 1
            i = np.searchsorted(s.times, a.time)
            raised += s.values[i:i + 3, 30].max() > 30
    assert 0.35 <= raised / total <= 0.75        # the personality's 45 %, plus raises that overlap


def test_nods_span_two_to_four_phones_and_sit_on_their_accent(corpus):
    count = 0
    for t in corpus:
        ev = t["events"]
        accents = ev.of_type("accent")
        for m in t["plan"].movements:
            if m.kind not in ("nod", "overshoot"):
                continue
            count += 1
            assert 2 <= _phone_overlap(ev.phones, m.start, m.end) <= 4
            vowel_start = accents[m.accent].time
            assert m.start <= vowel_start < m.end          # begins at or slightly before the accented vowel
    assert count > 150


def test_initial_movement_after_pauses(corpus):
    onsets = hits = 0
    for t in corpus:
        ph = t["events"].phones
        # speech onsets after a silence of at least 0.15 s (or the first phone), computed from the phones
        cur_sil, seen = 0.15, False
        starts = []
        for lab, s, e, _ in ph:
            if lab.startswith("_"):
                cur_sil += e - s
                continue
            if cur_sil >= 0.15 or not seen:
                starts.append(s)
            cur_sil, seen = 0.0, True
        inits = [m for m in t["plan"].movements if m.kind == "initial"]
        for s in starts:
            onsets += 1
            hits += any(m.start <= s <= m.start + 0.25 for m in inits)
    assert onsets >= 100
    assert hits / onsets >= 0.70


def _blink_starts(stream, threshold: float) -> np.ndarray:
    v = stream.values[:, 18]
    up = np.flatnonzero((v[1:] >= threshold) & (v[:-1] < threshold)) + 1
    return stream.times[up]


def test_blink_rate_in_conversation(corpus):
    pers = load_personality()
    n = sum(len(_blink_starts(t["layered"], 600)) for t in corpus)
    minutes = sum(t["layered"].duration for t in corpus) / 60
    rate = n / minutes
    lo, hi = pers["blink"]["range_per_min"]
    assert lo <= rate <= hi, rate
    assert abs(rate - 26) <= 26 * 0.25, rate          # the configured conversation rate (mostly speech)


def test_blink_rate_at_rest_and_asymmetry():
    silent = Prosody([], [], [], 300.0)
    stream, pl = generate(silent, fps=100)
    starts = _blink_starts(stream, 600)
    rate = starts.size / 5.0
    assert abs(rate - 17) <= 3.5, rate                # Bentivoglio et al.: 17/min at rest
    v = stream.values[:, 18].astype(float)
    i = int(np.argmax(v > 1000))                      # the first blink, at 100 fps
    peak = np.flatnonzero(v[i:] < 1000)[0] + i
    close = i - np.flatnonzero(v[:i] < 30)[-1]
    opening = np.flatnonzero(v[peak:] < 30)[0]
    assert close < opening                            # fast close, slower open (Trutoiu et al. 2011)


def test_blinks_fall_at_word_beginnings(corpus):
    near = total = 0
    for t in corpus:
        ev, pl = t["events"], t["plan"]
        words = np.array(ev.words)
        for s, c, _, _ in pl.blinks:
            closed = s + c / 2
            if not any(a <= closed < b for a, b in pl.speech):
                continue
            total += 1
            near += np.min(np.abs(words - closed)) <= 0.06
    assert total >= 30
    assert near / total >= 0.6


def test_head_faps_within_range(corpus):
    for f in (48, 49, 50):
        lo, hi = spec.fap(f).documented_range
        assert (lo, hi) == (-316200.0, 316200.0)     # D10 worked example
        for t in corpus:
            v = t["layered"].values[:, f - 1]
            assert t["layered"].mask[:, f - 1].all()
            assert lo <= v.min() and v.max() <= hi
            assert np.abs(v).max() <= 10.0 * AU_PER_DEG + 1   # the personality's limit (10°)
    pitch = np.concatenate([t["layered"].values[:, 47] for t in corpus])
    assert np.abs(pitch).max() > 1.5 * AU_PER_DEG      # it does nod
    for f in range(19, 39):
        if f in (27, 28, 29, 30):
            continue
        lo, hi = spec.fap(f).documented_range
        for t in corpus:
            v = t["layered"].values[:, f - 1]
            assert lo <= v.min() and v.max() <= hi, f


def test_axis_mix(corpus):
    axes = [m.axis for t in corpus for m in t["plan"].movements if m.kind != "initial"]
    share = {a: axes.count(a) / len(axes) for a in ("x", "y", "z", "xy")}
    assert share["x"] > share["y"] > share["z"] and share["xy"] > 0


def test_closures_stay_and_lips_untouched(corpus):
    for t in corpus:
        q = lipsync_quality(t["layered"], t["u"].speech.timings)
        assert q["bilabial"]["count"] > 0 and q["bilabial"]["share"] == 1.0
        lips = [c for c in range(68) if c + 1 not in range(19, 27) and c + 1 not in range(31, 39)
                and c + 1 not in (48, 49, 50)]
        assert np.array_equal(t["plain"].values[:, lips], t["layered"].values[:, lips])
        assert np.array_equal(t["plain"].expression, t["layered"].expression)


def test_emoticons_combine_with_prosody():
    _espeak()
    from mpeg4fa.speech.say import say

    text = "Bob ate my apple pie ;-) and maybe more :-O"
    u = say(text)
    plain, layered = u.stream, copy.deepcopy(u.stream)
    apply_prosody(layered, utterance_prosody(u))
    assert np.array_equal(plain.expression, layered.expression)        # FAP 2 as lipsync made it
    assert (plain.expression[:, 0] == 1).any() and (plain.expression[:, 0] == 6).any()
    wink = plain.values[:, 18]
    assert wink.max() > 500
    assert (layered.values[:, 18] >= wink - 1e-3).all()                # the wink stays, blinks add
    assert layered.values[:, 18].max() <= 1024 + 1e-3                  # never beyond a full closure
    assert lipsync_quality(layered, u.speech.timings)["bilabial"]["share"] == 1.0


def test_brows_rise_at_question_ends(corpus):
    checked = 0
    for t in corpus:
        s = t["layered"]
        for q in t["events"].of_type("question_end"):
            i = np.searchsorted(s.times, q.end - 0.02)
            assert s.values[max(i - 1, 0):i + 1, 30].max() > 60      # FAP 31 (ENS) raised
            checked += 1
    assert checked >= 10


def test_questions_and_boundaries_from_punctuation(corpus):
    for t in corpus:
        ev = t["events"]
        n_q = t["text"].count("?")
        assert len(ev.of_type("question_end")) == n_q
        assert len([b for b in ev.of_type("boundary") if b.kind == "sentence"]) == n_q + t["text"].count(".")
        assert len([b for b in ev.of_type("boundary") if b.kind == "comma"]) == t["text"].count(",")


def test_deterministic_by_seed(corpus):
    ev = corpus[0]["events"]
    a, _ = generate(ev, seed=5)
    b, _ = generate(ev, seed=5)
    c, _ = generate(ev, seed=6)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.mask, b.mask)
    assert not np.array_equal(a.values, c.values)
    d, _ = generate(parse_events(format_events(ev)), seed=5)       # through the events file
    assert np.allclose(a.values, d.values, atol=1.0)


def test_accents_are_espeaks_primary_stresses():
    """Independent check: the number of accents is the number of primary-stress marks ' that the espeak-ng
    program prints for the text (``espeak-ng -q -x``)."""
    _espeak()
    import shutil

    if not shutil.which("espeak-ng"):
        optional("espeak", "the espeak-ng program is not installed")
    from mpeg4fa.speech.say import say

    rng = random.Random(5)
    for _ in range(8):
        text = _sentence(rng)
        x = subprocess.run(["espeak-ng", "-q", "-x", "-v", "en-us", text], capture_output=True, text=True,
                           timeout=30).stdout
        ev = utterance_prosody(say(text))
        assert len(ev.of_type("accent")) == x.count("'"), (text, x)
        for a in ev.of_type("accent"):
            assert ev.phones[a.phone][3] == 1 and ev.phones[a.phone][1] == a.time


def test_same_text_same_draws_despite_tts_jitter():
    _espeak()
    from mpeg4fa.prosody.generator import content_key
    from mpeg4fa.speech.say import say

    text = "Did Peter bring the big purple map? Maybe, but not the boat."
    a, b = utterance_prosody(say(text)), utterance_prosody(say(text))
    pa, pb = plan(a), plan(b)
    assert content_key(a) == content_key(b)
    assert pa.primitives == pb.primitives and [m.axis for m in pa.movements] == [m.axis for m in pb.movements]
    assert all(abs(x[0] - y[0]) < 0.02 for x, y in zip(pa.blinks, pb.blinks))
    other = utterance_prosody(say("Please bring the big map from the boat."))
    assert content_key(other) != content_key(a)


def test_every_blink_is_seen_at_25_fps(corpus):
    for t in corpus:
        assert len(_blink_starts(t["layered"], 0.9 * 1024)) == len(t["plan"].blinks)


def test_single_nod_shape(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text("[accent]\nnod = 1.0\novershoot = 0\nswing = 0\nrepeat = 0\n[axis]\nx = 1\ny = 0\nz = 0\n"
                 "xy = 0\n[amplitude]\ndown = 1.0\n[idle]\nhead = 0\n[initial]\nprobability = 0\n")
    phones = [("_", 0, 0.5, 0), ("b", 0.5, 0.58, 0), ("a", 0.58, 0.75, 1), ("t", 0.75, 0.82, 0),
              ("a", 0.82, 0.9, 0), ("_", 0.9, 1.5, 0)]
    ev = from_phones(phones, [False, False, True, False, True, False], [0.5], None, 1.5)
    s, pl = generate(ev, load_personality(p), fps=200)
    m = pl.movements[0]
    assert m.kind == "nod" and m.axis == "x" and m.start == 0.5
    v = s.values[:, 47]
    assert v.max() > 0.7 * AU_PER_DEG                 # down (FAP 48 positive) ...
    assert abs(v[s.times > m.end + 0.01]).max() < 1.0  # ... and back: no residue
    assert abs(v[s.times < m.start - 0.01]).max() < 1.0


def test_events_from_timings_stress_digits():
    t = parse_timings("HH 0.2 0.3\nAH0 0.3 0.4\nL 0.4 0.5\nOW1 0.5 0.7\n", "t.txt")
    ev = from_timings(t)
    acc = ev.of_type("accent")
    assert [a.time for a in acc] == [0.5]
    assert ev.of_type("boundary")[-1].kind == "sentence"


def test_events_from_audio():
    _espeak()
    from mpeg4fa.speech.say import say

    u = say("Peter picked a few purple plums. Please bring the big map from the boat.")
    ev = from_audio(u.speech.samples, u.speech.sample_rate)
    text_acc = [a.time for a in utterance_prosody(u).of_type("accent")]
    acc = ev.of_type("accent")
    assert len(acc) >= 3
    near = sum(min(abs(a.time - x) for x in text_acc) <= 0.3 for a in acc)
    assert near / len(acc) >= 0.6
    assert ev.of_type("pause")                       # the pause between the sentences


def test_events_json_round_trip(tmp_path, corpus):
    ev = corpus[1]["events"]
    p = tmp_path / "e.json"
    write_events(ev, p)
    back = read_events(p)
    assert back.source == str(p)
    back.source = ev.source
    assert format_events(back) == format_events(ev)
    assert [e.type for e in back.events] == [e.type for e in ev.events]


_event = st.builds(lambda typ, t, d, s, k: Event(typ, t, t + d, s, k if typ == "boundary" else ""),
                   st.sampled_from(["accent", "boundary", "question_end", "pause"]),
                   st.floats(0, 100, allow_nan=False), st.floats(0, 5, allow_nan=False),
                   st.floats(0, 1, allow_nan=False), st.sampled_from(["comma", "clause", "sentence"]))


@settings(max_examples=60, deadline=None)
@given(st.lists(_event, max_size=20))
def test_events_property_round_trip(events):
    p = Prosody([Event(e.type, round(e.time, 6), round(float(e.end), 6), round(e.strength, 4), e.kind)
                 for e in events], [], [], 0.0)
    q = parse_events(format_events(p), p.source)
    assert format_events(q) == format_events(p)


_phone = st.tuples(st.sampled_from(["a", "t", "_", "m"]), st.floats(0.01, 0.6), st.sampled_from([0, 1, 2]))


@settings(max_examples=40, deadline=None)
@given(st.lists(_phone, min_size=1, max_size=40), st.integers(0, 2**32 - 1), st.sampled_from([10.0, 25.0, 60.0]))
def test_generator_property_ranges(raw, seed, fps):
    """Any phones, any seed, any rate: finite values, inside every FAP's documented range (D10)."""
    phones, t = [], 0.0
    for lab, d, stress in raw:
        phones.append((lab, t, t + d, stress if lab == "a" else 0))
        t += d
    ev = from_phones(phones, [p[0] == "a" for p in phones], [p[1] for p in phones if p[0] == "t"], None, t)
    s, _ = generate(ev, fps=fps, seed=seed)
    assert s.n_frames == max(1, math.ceil(t * fps - 1e-9))
    v = s.values.astype(float)
    assert np.isfinite(v).all()
    for f in range(19, 51):
        if s.mask[:, f - 1].any():
            lo, hi = spec.fap(f).documented_range
            assert lo <= v[:, f - 1].min() and v[:, f - 1].max() <= hi, f
    assert np.abs(v[:, 47:50]).max() <= 10 * AU_PER_DEG + 1


def test_events_fuzz():
    base = format_events(Prosody([Event("accent", 0.1, 0.2, 1.0, phone=0), Event("pause", 0.3, 0.5),
                                  Event("boundary", 0.3, kind="comma")], [("a", 0.1, 0.2, 1)], [0.1], 0.6))
    rng = random.Random(1)
    for _ in range(1500):
        s = list(base)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(s))
            op = rng.random()
            if op < 0.4:
                s[i] = rng.choice('{}[],:"0123456789.-eE ntruefalsx\n')
            elif op < 0.7:
                del s[i]
            else:
                s.insert(i, rng.choice('{}[],:"0.9-'))
        try:
            parse_events("".join(s), "f.json")
        except ParseError as exc:
            assert exc.location().startswith("f.json")


@pytest.mark.parametrize("doc,where", [
    ('{"events": [\n {"type": "nod", "time": 1}\n]}', "e.json:2:2"),
    ('{"events": [\n {"type": "accent", "time": -1}\n]}', "e.json:2:2"),
    ('{"events": [\n {"type": "boundary", "time": 1, "kind": "x"}\n]}', "e.json:2:2"),
    ('{"events": [\n {"type": "accent" "time": 1}\n]}', "e.json:2:20"),
])
def test_events_errors_positioned(doc, where):
    with pytest.raises(ParseError) as ei:
        parse_events(doc, "e.json")
    assert ei.value.location() == where


@pytest.mark.parametrize("text,where,words", [
    ("[accent]\nnod = 1.5\n", "3", "probability"),
    ("[accent]\nnod = 0.42\nswing = 0.7\n", "3:9", "more than 1"),
    ("[blink]\nrate = 3\n", "2:1", "unknown key"),
    ("[amplitude]\nx = {dist = \"normal\", mean = 2, sd = 1, min = 3, max = 1}\n", "2:47", "above max"),
    ("[axis]\nx = 0.5\n", "2:5", "sum to 1"),
    ("[accent\nnod = 1\n", "1:", "invalid TOML"),
    ("[mood]\nhappy = 1\n", "1:2", "unknown table"),
])
def test_personality_errors_positioned(tmp_path, text, where, words):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ValidationError) as ei:
        load_personality(p)
    loc = ei.value.location()
    assert loc.startswith(f"{p}:") and words in ei.value.message
    if where == "3":
        assert loc == f"{p}:2:7"
    else:
        assert loc.startswith(f"{p}:{where}")


def test_shipped_calm_personality(corpus):
    from mpeg4fa.prosody import personality_names

    assert {"default", "calm"} <= set(personality_names())
    calm = load_personality("calm")
    assert calm.name == "calm" and calm["accent"]["nod"] == 0.30
    assert calm["gaze"] == load_personality()["gaze"]                 # the rest from the default
    ev = corpus[2]["events"]
    s, pl = generate(ev, calm)
    d, _ = generate(ev)
    assert np.abs(s.values[:, 47]).max() < np.abs(d.values[:, 47]).max()
    assert np.abs(s.values[:, 47:50]).max() <= 6 * AU_PER_DEG + 1


def test_default_personality_is_the_paper_speaker():
    p = load_personality()
    assert (p["accent"]["nod"], p["accent"]["overshoot"], p["accent"]["swing"]) == (0.42, 0.18, 0.20)
    assert (p["blink"]["rest_per_min"], p["blink"]["conversation_per_min"]) == (17, 26)
    assert p["initial"]["probability"] >= 0.7
    assert p["axis"]["x"] > p["axis"]["y"] > p["axis"]["z"]


# ------------------------------------------------------------------ CLI
def _run(*args, cwd=None):
    return subprocess.run([CLI, *args], capture_output=True, text=True, cwd=cwd, timeout=120)


def test_cli_bad_personality_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[accent]\nnod = 0.5\novershoot = 0.4\nswing = 0.4\n")
    out = tmp_path / "x.fap"
    ev = tmp_path / "e.json"
    write_events(Prosody([Event("accent", 0.2, 0.3)], [], [0.1], 1.0), ev)
    r = _run("prosody", str(ev), "-o", str(out), "--personality", str(bad))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0
    assert r.stderr.startswith(f"{bad}:4:9: error: ") and "Traceback" not in r.stderr
    assert not out.exists()
    r = _run("lipsync", str(ev), "-o", str(out), "--prosody", str(bad))
    assert r.returncode == 2 and r.stderr.startswith(f"{bad}:4:9: error: ") and not out.exists()


def test_cli_demo_and_say_check_the_personality_first(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[blink]\nrest_per_min = -1\n")
    out = tmp_path / "demo"
    r = _run("demo", "-o", str(out), "--no-video", "--prosody", str(bad))
    assert r.returncode == 2 and r.stderr.startswith(f"{bad}:2:16: error: ") and not out.exists()
    r = _run("say", "hello", "-o", str(tmp_path / "s.fap"), "--prosody", str(bad))
    assert r.returncode == 2 and r.stderr.startswith(f"{bad}:2:16: error: ")
    assert not (tmp_path / "s.fap").exists() and not (tmp_path / "s.wav").exists()


def test_cli_lipsync_bookmarks_and_prosody(tmp_path):
    """espeak-ng events with an SSML <mark> (an expression bookmark) -> lipsync --prosody on: the expression,
    the closures and the head movement together."""
    _espeak()
    from mpeg4fa.fap import read_fap
    from mpeg4fa.speech import read_timings
    from mpeg4fa.speech.espeak import synthesize

    sp = synthesize('<speak>Bob made <mark name="emo:joy"/>my mobile map, maybe.</speak>', ssml=True)
    ev = tmp_path / "ev.json"
    ev.write_text(json.dumps(sp.events))
    o = tmp_path / "o.fap"
    r = _run("lipsync", str(ev), "-o", str(o), "--prosody", "on")
    assert r.returncode == 0, r.stderr
    s = read_fap(o)
    assert (s.expression[:, 0] == 1).any() and s.expression[:, 1].max() > 0     # joy from the mark
    assert s.mask[:, 47].all() and np.abs(s.values[:, 47]).max() > 0
    q = lipsync_quality(s, read_timings(ev))
    assert q["bilabial"]["count"] >= 5 and q["bilabial"]["share"] == 1.0


def test_cli_missing_input_file(tmp_path):
    out = tmp_path / "x.fap"
    for name in ("missing.json", "missing.wav"):
        r = _run("prosody", str(tmp_path / name), "-o", str(out))
        assert r.returncode == 2 and "no such file" in r.stderr and not out.exists()


def test_cli_prosody_from_events_and_timings(tmp_path):
    from mpeg4fa.fap import read_fap

    ev = tmp_path / "e.json"
    phones = [("_", 0, 0.3, 0), ("m", 0.3, 0.4, 0), ("a", 0.4, 0.6, 1), ("p", 0.6, 0.7, 0), ("_", 0.7, 1.2, 0)]
    write_events(from_phones(phones, [False, False, True, False, False], [0.3], None, 1.2), ev)
    a, b = tmp_path / "a.fap", tmp_path / "b.fap"
    assert _run("prosody", str(ev), "-o", str(a), "--seed", "3").returncode == 0
    assert _run("prosody", str(ev), "-o", str(b), "--seed", "3").returncode == 0
    assert a.read_bytes() == b.read_bytes()
    s = read_fap(a)
    assert s.n_frames == 30 and s.mask[:, 47].all() and not s.mask[:, 2].any()
    t = tmp_path / "t.txt"
    t.write_text("_ 0 0.3\nm 0.3 0.4\nɑ 0.4 0.6\np 0.6 0.7\n_ 0.7 1.2\n")
    o = tmp_path / "l.fap"
    r = _run("lipsync", str(t), "-o", str(o), "--prosody", "on")
    assert r.returncode == 0, r.stderr
    assert read_fap(o).mask[:, 47].all()
    r = _run("lipsync", str(t), "-o", str(o))
    assert not read_fap(o).mask[:, 47].any()          # off by default for lipsync


def test_cli_prosody_text_and_say(tmp_path):
    _espeak()
    from mpeg4fa.fap import read_fap

    r = _run("prosody", "Is this the open face? Yes, it is.", "-o", str(tmp_path / "h.fap"), "--json",
             "--events", str(tmp_path / "h.json"))
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["events"]["question_end"] == 1 and info["events"]["accent"] >= 3
    assert read_events(tmp_path / "h.json").of_type("question_end")
    r = _run("say", "Peter picked a few purple plums.", "-o", str(tmp_path / "s.fap"))
    assert r.returncode == 0, r.stderr
    s = read_fap(tmp_path / "s.fap")
    assert s.mask[:, 47].all() and s.mask[:, 18].all()    # on by default for say
    r = _run("say", "Peter picked a few purple plums.", "-o", str(tmp_path / "c.fap"), "--prosody", "calm")
    assert r.returncode == 0, r.stderr
    r = _run("say", "Peter picked a few purple plums.", "-o", str(tmp_path / "n.fap"), "--prosody", "off")
    assert not read_fap(tmp_path / "n.fap").mask[:, 47].any()
    r = _run("prosody", str(tmp_path / "s.wav"), "-o", str(tmp_path / "w.fap"), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["input"] == "audio"
