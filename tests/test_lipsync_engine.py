"""Coarticulation engine on FAP curves: guaranteed bilabial closure, labiodental tuck, rounding look-ahead,
short-phoneme undershoot, FAP ranges (D10), C¹ curves, expressions — on the fixtures and generated timings.

The mouth opening is recomputed here from the FAP definitions (faps.csv / MPEG4-FBA.md §2.1): FAP 4 lowers
FP 2.2, FAP 5 raises 2.3, and open_jaw (FAP 3) leaves the lip contour alone, so gap(2.2 − 2.3) = −P4 − P5
in MNS units.  Under the other convention (the lower lip rides on the jaw: FAP 3 lowers 2.3 by P3 × MNS,
``jaw_gain=1``) it is P3 − P4 − P5; the closure tests run under both.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mpeg4fa import spec
from mpeg4fa.quality import lipsync_quality
from mpeg4fa.speech import Timings, curves, lipsync, load_phoneme_set, read_timings
from mpeg4fa.speech.lipsync import apply_expressions, parse_bookmark
from mpeg4fa.speech.say import emoticons_to_ssml
from mpeg4fa.speech.timings import Bookmark

EN = load_phoneme_set("en")
CLOSURE_BOUND = 20.0   # MNS units (facedefs/phonemes.toml [rules.quality])


def gap_of(values, jaw_gain=0.0):
    v = np.asarray(values, np.float64)
    return jaw_gain * v[:, 2] - v[:, 3] - v[:, 4]


def frames_inside(times, s, e):
    inside = np.flatnonzero((times >= s - 1e-9) & (times <= e + 1e-9))
    if inside.size:
        return inside
    return np.array([int(np.argmin(np.abs(times - (s + e) / 2)))])


def seq(spec_str, dur=0.1, gap=0.0):
    """'p a: m' -> Timings in espeak mnemonics, each phoneme ``dur`` s (a list gives one per phoneme)."""
    labels = spec_str.split()
    durs = dur if isinstance(dur, list) else [dur] * len(labels)
    s, e, t = [], [], 0.0
    for d in durs:
        s.append(t)
        t += d
        e.append(t)
        t += gap
    return Timings(labels, s, e, alphabet="espeak", duration=t + 0.2)


ESPEAK_ALL = sorted({n for ph in EN.phonemes.values() for n in ph.espeak})


@st.composite
def random_timings(draw):
    n = draw(st.integers(1, 25))
    labels = draw(st.lists(st.sampled_from(ESPEAK_ALL + ["p", "b", "m", "f", "v"] * 4), min_size=n, max_size=n))
    durs = draw(st.lists(st.floats(0.012, 0.3), min_size=n, max_size=n))
    gaps = draw(st.lists(st.sampled_from([0.0, 0.0, 0.0, 0.05]), min_size=n, max_size=n))
    s, e, t = [], [], draw(st.floats(0, 0.3))
    for d, g in zip(durs, gaps):
        s.append(t)
        t += d
        e.append(t)
        t += g
    return Timings(labels, s, e, alphabet="espeak")


def _shares_frame_with_bilabial(t, times, fr):
    """A labiodental's only frame can be the one a neighbouring bilabial claims: the bilabial wins."""
    for j, lab in enumerate(t.labels):
        if EN.lookup(lab, "espeak").closure == "bilabial" and np.intersect1d(
                frames_inside(times, t.start[j], t.end[j]), fr).size == fr.size:
            return True
    return False


def check_closures(t: Timings, stream, jaw_gain=0.0):
    times, gap = stream.times, gap_of(stream.values, jaw_gain)
    n = 0
    for i, lab in enumerate(t.labels):
        ph = EN.lookup(lab, "espeak")
        fr = frames_inside(times, t.start[i], t.end[i])
        if ph.closure == "bilabial":
            assert gap[fr].min() <= CLOSURE_BOUND, (lab, t.start[i], gap[fr])
            n += 1
        if ph.closure == "labiodental" and not _shares_frame_with_bilabial(t, times, fr):
            # lower lip raised above its jaw-carried position to the upper teeth, and tucked behind the upper lip
            lower = stream.values[fr, 4] - jaw_gain * stream.values[fr, 2]   # lower lip above neutral
            assert lower.max() >= 0.5 * 40.0
            assert (stream.values[fr, 15] - stream.values[fr, 16]).min() <= -0.5 * 120.0
    return n


@settings(max_examples=60, deadline=None)
@given(random_timings(), st.sampled_from([25.0, 30.0, 60.0, 12.5]), st.sampled_from([0.0, 1.0, 0.6]))
def test_bilabials_always_close_and_ranges_hold(t, fps, jaw_gain):
    stream = lipsync(t, fps=fps, jaw_gain=jaw_gain)
    check_closures(t, stream, jaw_gain)
    for f in range(3, 69):
        m = stream.mask[:, f - 1]
        if m.any():
            lo, hi = spec.fap(f).documented_range
            v = stream.values[m, f - 1]
            assert lo <= v.min() and v.max() <= hi, f
    assert np.isfinite(stream.values).all()


def test_fixtures_close_and_protrude(realdata):
    total = 0
    for p in sorted((realdata / "speech").glob("*.json")):
        t = read_timings(p)
        stream = lipsync(t, fps=25)
        total += check_closures(t, stream)
        q = lipsync_quality(stream, t)
        assert q["bilabial"]["share"] == 1.0 and q["range_violations"] == []
        if q["rounded"]["count"]:
            assert q["rounded"]["share"] == 1.0
    # every /p b m/ event of the fixtures was checked (counted here from the raw event lists)
    import json

    expected = sum(e["type"] == "phoneme" and e["phoneme"] in ("p", "b", "m")
                   for p in (realdata / "speech").glob("*.json") for e in json.loads(p.read_text()))
    assert total == expected >= 10


def test_closure_holds_with_an_open_jaw():
    # /m/ squeezed between two open vowels: the jaw stays open, the lips must still close (FAP 5 compensates)
    t = seq("A: m A:", dur=[0.25, 0.06, 0.25])
    for jg in (0.0, 1.0):
        s = lipsync(t, fps=100, jaw_gain=jg)
        fr = frames_inside(s.times, 0.25, 0.31)
        assert s.values[fr, 2].max() > 60          # jaw clearly open during the closure
        assert gap_of(s.values, jg)[fr].max() <= CLOSURE_BOUND
        assert gap_of(s.values, jg)[frames_inside(s.times, 0.1, 0.15)].min() > 150   # open vowel is open
    # standard convention: the lower lip parts by itself (FAP 5 < 0) for the open vowel
    s = lipsync(t, fps=100)
    assert s.values[frames_inside(s.times, 0.1, 0.15), 4].max() < -150


def test_short_bilabial_between_frames_still_closes():
    t = seq("A: p A:", dur=[0.21, 0.012, 0.2])         # 12 ms: no 25 fps frame falls inside
    s = lipsync(t, fps=25)
    assert not ((s.times >= 0.21) & (s.times <= 0.222)).any()
    nearest = int(np.argmin(np.abs(s.times - 0.216)))
    assert gap_of(s.values)[nearest] <= CLOSURE_BOUND


def test_bilabial_wins_a_shared_frame():
    t = seq("A: f b A:", dur=[0.2, 0.012, 0.012, 0.2])
    s = lipsync(t, fps=25)
    k = int(np.argmin(np.abs(s.times - 0.212)))
    assert gap_of(s.values)[k] <= CLOSURE_BOUND


def test_rounding_spreads_ahead_into_consonants():
    tu = lipsync(seq("s t r u:"), fps=100)
    ti = lipsync(seq("s t r i:"), fps=100)
    k = int(0.05 * 100)                                   # centre of /s/
    assert tu.values[k, 16] > ti.values[k, 16] + 50
    assert tu.values[k, 16] >= 0.5 * 0.8 * 260          # look-ahead: spread × /u/ protrusion, blended
    # no spreading across a pause
    tp = lipsync(seq("s _ u:", dur=[0.1, 0.4, 0.1]), fps=100)
    assert tp.values[5, 16] < 40


def test_rounded_vowels_dominate_protrusion():
    t = seq("t u: t", dur=[0.08, 0.12, 0.08])
    s = lipsync(t, fps=100)
    fr = frames_inside(s.times, 0.08, 0.2)
    assert s.values[fr, 16].max() >= 0.9 * 260
    assert s.values[fr, 5].min() < -100          # corners narrow (stretch negative)


def test_short_vowels_are_not_over_articulated():
    long_ = lipsync(seq("t A: t", dur=[0.08, 0.25, 0.08]), fps=200)
    short = lipsync(seq("t A: t", dur=[0.08, 0.04, 0.08]), fps=200)
    target = EN.lookup("A:", "espeak").targets[EN.channels.index("jaw")]
    assert long_.values[:, 2].max() > 0.9 * target
    assert short.values[:, 2].max() < 0.75 * long_.values[:, 2].max()


def _c1_ratio(t, fap_cols, t0, t1):
    """max |second difference| at step h and h/10: ≈100 for a C¹ curve, ≈10 at a kink."""
    out = []
    for h in (1e-3, 1e-4):
        x = np.arange(t0, t1, h)
        f = curves(t, x)[:, fap_cols]
        out.append(np.abs(np.diff(f, 2, axis=0)).max(axis=0))
    return out[0] / np.maximum(out[1], 1e-12), out


def test_curves_are_c1():
    t = seq("_ h @ l oU w E l k @ m p i: f v u: b _", dur=0.07)
    cols = [2, 3, 4, 5, 15, 16, 43, 45]
    ratio, (d_coarse, _) = _c1_ratio(t, cols, 0.0, t.duration)
    for c, r, d in zip(cols, ratio, d_coarse):
        if d > 1e-6:
            assert r > 50, (c + 1, r)


def test_kink_detector_detects_a_kink():
    # guard for the C¹ check: |t| has a kink, and the ratio there is about 10
    x1, x2 = np.arange(-0.1, 0.1, 1e-3), np.arange(-0.1, 0.1, 1e-4)
    r = np.abs(np.diff(np.abs(x1), 2)).max() / np.abs(np.diff(np.abs(x2), 2)).max()
    assert r < 20


def test_sampled_stream_equals_curves_away_from_closures():
    t = seq("s A: l i: s", dur=0.1)
    s = lipsync(t, fps=25)
    c = curves(t, s.times)
    m = s.mask[0]
    assert np.allclose(s.values[:, m], c[:, m].astype(np.float32))


def test_empty_and_pause_only():
    s = lipsync(Timings([], [], [], duration=0.5), fps=25)
    assert s.n_frames >= 12 and np.abs(s.values).max() == 0
    s = lipsync(seq("_", dur=1.0), fps=25)
    assert np.abs(s.values).max() == 0


def test_unknown_phoneme_is_a_positioned_error():
    from mpeg4fa.errors import ParseError
    from mpeg4fa.speech import parse_plain

    t = parse_plain("p 0 0.1\nQQQ 0.1 0.2\n", "x.txt")
    with pytest.raises(ParseError) as ei:
        lipsync(t)
    assert (ei.value.lineno, ei.value.colno) == (2, 1) and "QQQ" in ei.value.msg


def test_spanish_set_drives_the_engine():
    t = Timings(["b", "a", "B", "a"], [0, 0.08, 0.25, 0.33], [0.08, 0.25, 0.33, 0.5], alphabet="espeak")
    s = lipsync(t, fps=100, lang="es")
    g = gap_of(s.values)
    assert g[frames_inside(s.times, 0, 0.08)].max() <= CLOSURE_BOUND     # stop [b] closes
    assert g[frames_inside(s.times, 0.25, 0.33)].min() > CLOSURE_BOUND   # approximant [β] does not


# ------------------------------------------------------------------------------------------ expressions
def test_emoticons_become_marks_at_their_word():
    ssml, found = emoticons_to_ssml("Hello there :-) & bye ;-)")
    assert found == [":-)", ";-)"]
    assert ssml == '<speak>Hello <mark name="emo::-)"/>there  &amp; <mark name="emo:;-)"/>bye </speak>'
    ssml, _ = emoticons_to_ssml(":-( sad")
    assert ssml.startswith('<speak><mark name="emo::-("/>')


def test_expression_bookmarks_fill_fap2():
    t = seq("h @ l oU", dur=0.1)
    t.duration = 3.0
    t.bookmarks = [Bookmark(0.5, "emo::-)"), Bookmark(2.0, "emo::-(")]
    s = lipsync(t, fps=25)
    assert s.mask[:, 1].all()
    e = s.expression
    assert e[0, 1] == 0                                  # nothing before the first mark
    k = int(0.9 * 25)
    assert (e[k, 0], e[k, 1]) == (1, 50)                 # joy at full emoticon intensity
    k = int(2.5 * 25)
    assert e[k, 0] == 2 and e[k, 1] == 50                # then sadness
    assert ((e[:, 1] >= 0) & (e[:, 1] <= 63)).all() and ((e[:, 3] >= 0) & (e[:, 3] <= 63)).all()
    assert parse_bookmark(Bookmark(0, "emo:surprise:30")).expression == 6
    assert parse_bookmark(Bookmark(0, "other")) is None


def test_wink_closes_left_eyelid():
    from mpeg4fa.fap.stream import FapStream

    s = FapStream.empty(50, 25)
    apply_expressions(s, [parse_bookmark(Bookmark(1.0, "emo:;-)"))])
    assert s.mask[:, 18].all() and s.values[25, 18] == pytest.approx(900.0)
    assert s.values[0, 18] == 0


def test_viseme_track_follows_the_standard_table():
    t = seq("p A: f", dur=0.24)                     # centres 0.12, 0.36, 0.60 s fall on 25 fps frames
    s = lipsync(t, fps=25, visemes=True)
    assert s.mask[:, 0].all() and not lipsync(t, fps=25).mask[:, 0].any()
    v = s.viseme
    # viseme numbers from visemes.csv: p -> 1 (PP), A: -> 10 (aa), f -> 2 (FF); centre frames are pure
    for centre, num in ((0.12, 1), (0.36, 10), (0.6, 2)):
        k = int(round(centre * 25))
        assert (v[k, 0], v[k, 2]) == (num, 63)
    k = int(round(0.24 * 25))                      # boundary p|A: : an equal mix of the two
    assert {int(v[k, 0]), int(v[k, 1])} == {1, 10} and v[k, 2] == 32


def test_frame_limit():
    from mpeg4fa.errors import LimitError

    with pytest.raises(LimitError, match="the limit is"):
        lipsync(Timings(["p"], [0.0], [80_000.0]), fps=200)
