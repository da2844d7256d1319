"""Lip sync in any espeak-ng language (issue 23): IPA labels parsed into articulatory descriptions
(facedefs/ipa.toml), phonemes derived from them, ``--lang`` on every speech command, and the language matrix
measured on the decoded default-model mesh.

Expected values come from the IPA chart (place/manner, height/backness/rounding of each symbol) and from
the physical criteria of the issue (lips closed: inner-lip gap ≤ 20 MNS counts; rounded vowels protrude ≥ 60
MNS, the phoneme set's protrusion bound; the lower lip tucked behind the upper ≥ 40 MNS; open vowels drop the
chin more than close ones), never from the derivation's own numbers.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
import unicodedata
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _support import optional
from mpeg4fa.errors import MissingDependencyError, UnsupportedError
from mpeg4fa.speech import espeak, lipsync, load_phoneme_set
from mpeg4fa.speech.ipa import ipa_table, parse_label

CLI = str(Path(sys.executable).with_name("mpeg4fa"))


def _espeak():
    try:
        espeak.load_library()
    except MissingDependencyError:
        optional("espeak", "libespeak-ng is not installed (apt-get install espeak-ng)")


def samples() -> dict[str, str]:
    from mpeg4fa._data import data_dir

    return tomllib.loads((data_dir("facedefs") / "languages.toml").read_text(encoding="utf-8"))["sample"]


# -- the IPA parser ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("label, bases, feats", [
    ("p", ["p"], {"place": "bilabial", "manner": "plosive", "voiced": False}),
    ("ɔ̃", ["ɔ"], {"round": True, "nasal": True}),
    ("bʰ", ["b"], {"aspirated": True, "voiced": True}),
    ("kʷ", ["k"], {"labialized": True, "place": "velar"}),
    ("mʲ", ["m"], {"palatalized": True}),
    ("ˈaː", ["a"], {"length": 2.0, "height": 1.0}),
    ("tʃ", ["t", "ʃ"], {}),
    ("t͡s", ["t", "s"], {}),
    ("ma5", ["m", "a"], {}),                  # espeak-ng's tone digits carry nothing visible
    ("ɯᵝ", ["ɯ"], {"compressed": True}),
    ("e̞", ["e"], {}),
])
def test_parse_label(label, bases, feats):
    segs = parse_label(label)
    assert [s.base for s in segs] == bases
    for k, v in feats.items():
        assert segs[0].features[k] == v


def test_composed_and_decomposed_spellings_parse_alike():
    for label in ("ä", "ɔ̃", "ẽ", "ü"):
        a, b = parse_label(unicodedata.normalize("NFC", label)), parse_label(unicodedata.normalize("NFD", label))
        assert a is not None and [(s.base, s.features) for s in a] == [(s.base, s.features) for s in b]
    assert parse_label("e̞")[0].features["height"] == pytest.approx(0.33 + 0.08)   # lowered close-mid
    assert parse_label("XYZ") is None and parse_label("ʲ") is None and parse_label("") is None


def test_chart_order_gives_targets_in_order():
    """Derived targets follow the IPA chart: jaw opening grows with height along each column, rounded vowels
    protrude and narrow the lips, unrounded front vowels spread them, bilabial stops and nasals close, f v
    tuck, ɸ β do not promise a closure, labialised consonants protrude."""
    ps = load_phoneme_set("ipa")
    jaw, pro, st_ = (ps.channels.index(c) for c in ("jaw", "protrude", "stretch"))
    for column in (["i", "e", "ɛ", "a"], ["u", "o", "ɔ", "ɒ"], ["y", "ø", "œ", "ɶ"], ["ɯ", "ɤ", "ʌ", "ɑ"]):
        j = [ps.lookup(v, "ipa").targets[jaw] for v in column]
        assert j == sorted(j) and j[0] < j[-1], column
    for v, table in ipa_table()["vowels"].items():
        ph = ps.lookup(v, "ipa")
        assert ph.is_vowel and ph.rounded == table["round"]
        if table["round"]:
            assert ph.targets[pro] > 100 and ph.targets[st_] < 0, v
        elif table["back"] < 0.5:
            assert ph.targets[st_] > 0 and ph.targets[pro] <= 0, v
    for c in ("p", "b", "m", "ɓ", "pʰ", "mʲ"):
        assert ps.lookup(c, "ipa").closure == "bilabial", c
    for c in ("f", "v", "ɱ"):
        assert ps.lookup(c, "ipa").closure == "labiodental", c
    for c in ("ɸ", "β", "t", "k", "s", "w"):
        assert ps.lookup(c, "ipa").closure is None, c
    assert ps.lookup("kʷ", "ipa").targets[pro] > ps.lookup("k", "ipa").targets[pro] + 100
    pf = ps.lookup("pf", "ipa")
    assert [p for p, _ in pf.split] == ["p", "f"] and pf.closure == "bilabial"
    assert ps.lookup("aɪ", "ipa").split[0][1] > 0.5            # the diphthong's first part is longer


@settings(max_examples=150, deadline=None)
@given(st.text(alphabet=st.sampled_from(sorted(set(ipa_table()["consonants"]) | set(ipa_table()["vowels"])
                                                | set(ipa_table()["modifiers"]) | {"ˈ", "5", "͡", "x", "Q", "("})),
               max_size=6))
def test_fuzz_any_label_derives_or_is_refused(label):
    """Any string of IPA pieces: a phoneme whose FAPs lie in their documented ranges (D10, checked when it
    is built), or None — never an exception."""
    from mpeg4fa.speech.ipa import canonical

    ps = load_phoneme_set("ipa")
    ph = ps.lookup(label, "ipa")
    if ph is not None:
        assert np.isfinite(ph.targets).all() and (ph.dominance >= 0).all()
    c = canonical(label)
    if c is not None:            # round trip: the canonical spelling parses to the same segments
        assert canonical(c) == c
        assert [(x.base, x.features) for x in parse_label(c)] == [(x.base, x.features) for x in parse_label(label)]


# -- languages and errors ----------------------------------------------------------------------------------
def test_hand_written_sets_are_kept():
    en, es = load_phoneme_set("en"), load_phoneme_set("es")
    assert en.events == "mnemonic" and es.events == "mnemonic" and en.lookup("a", "espeak").name == "æ"
    assert load_phoneme_set("en-gb") is en
    # an IPA label the English table lacks is derived instead of refused
    assert en.lookup("ø", "ipa").rounded and en.lookup("XYZ", "espeak") is None


def test_unknown_language_lists_close_matches():
    with pytest.raises(UnsupportedError, match=r"close matches: fr"):
        load_phoneme_set("frr")
    with pytest.raises(UnsupportedError, match="no voice 'zz-nope'"):
        load_phoneme_set("zz-nope")


@pytest.mark.parametrize("args", [["say", "bonjour", "--lang", "frr"], ["lipsync", "TIMINGS", "--lang", "deu"]])
def test_cli_unknown_language_is_one_line_exit_2(tmp_path, args):
    src = tmp_path / "t.txt"
    src.write_text("p 0 0.1\na 0.1 0.3\n")
    out = tmp_path / "o.fap"
    args = [str(src) if a == "TIMINGS" else a for a in args]
    r = subprocess.run([CLI, *args, "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and not out.exists()
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "error: unknown language" in lines[0] and "close matches" in lines[0], r.stderr


def test_lipsync_cli_lang_de_textgrid_in_ipa(tmp_path):
    """``lipsync --lang de timings.TextGrid``: an IPA TextGrid (as MFA writes them) of German phonemes that
    no hand-written table holds."""
    from mpeg4fa.speech import Timings, format_textgrid

    labels = ["", "pf", "ɛ", "r", "t", "ʃ", "øː", "n", "m", "ʊ", "t", "ɐ", ""]
    t = np.arange(len(labels) + 1) * 0.09
    tg = tmp_path / "t.TextGrid"
    tg.write_text(format_textgrid(Timings(labels, t[:-1], t[1:], alphabet="ipa")), encoding="utf-8")
    out = tmp_path / "o.fap"
    r = subprocess.run([CLI, "lipsync", str(tg), "--lang", "de", "-o", str(out), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["phonemes"] >= 11
    from mpeg4fa.fap import read_fap

    s = read_fap(out)
    gap = -s.values[:, 3] - s.values[:, 4]
    for i, lab in enumerate(labels):
        if lab in ("pf", "m"):       # the bilabial closes inside its interval (pf: in its first part)
            fr = (s.times >= t[i]) & (s.times <= t[i + 1])
            assert gap[fr].min() <= 20, lab


def test_espeak_mnemonic_events_of_a_derived_language():
    """espeak-ng's own mnemonics (not IPA) of a language without a table go through facedefs/espeak_ipa.toml."""
    _espeak()
    from mpeg4fa.quality import lipsync_quality

    sp = espeak.synthesize("Papa malt ein Bild von Mama.", voice="de")
    assert sp.timings.alphabet == "espeak"
    q = lipsync_quality(lipsync(sp.timings, lang="de"), sp.timings, lang="de")
    assert q["bilabial"]["count"] >= 5 and q["bilabial"]["share"] == 1.0
    assert q["labiodental"]["count"] >= 1 and q["labiodental"]["share"] == 1.0


# -- the language matrix -----------------------------------------------------------------------------------
FAMILIES = {"en": "Germanic", "de": "Germanic", "nl": "Germanic", "es": "Romance", "fr": "Romance",
            "it": "Romance", "pt": "Romance", "pl": "Slavic", "ru": "Slavic", "fi": "Uralic", "tr": "Turkic",
            "hi": "Indo-Aryan", "cmn-latn-pinyin": "Sino-Tibetan", "ja": "Japonic", "ar": "Semitic",
            "sw": "Bantu"}


@pytest.fixture(scope="module")
def default_model():
    from mpeg4fa.model import load_model
    from mpeg4fa.quality import closure_calibration

    m = load_model(None)
    return m, closure_calibration(m)


def test_matrix_covers_twelve_languages_of_several_families():
    assert set(FAMILIES) <= set(samples())
    assert len(FAMILIES) >= 12 and len(set(FAMILIES.values())) >= 9


def test_mesh_measures_are_what_the_mesh_says(default_model):
    """mesh_articulation's gap is the inner-lip gap of mesh_lip_gap (tests/test_lipsync_mesh.py) in MNS."""
    _espeak()
    from mpeg4fa import decode
    from mpeg4fa.quality import lip_vertices, mesh_lip_gap
    from mpeg4fa.quality.articulation import mesh_articulation
    from mpeg4fa.quality.lipsync import interval_frames
    from mpeg4fa.speech.say import say

    model, cal = default_model
    u = say("Papa fume", lang="fr", calibration=cal)
    rows = mesh_articulation(model, u.stream, u.speech.timings, u.phoneme_set)
    gap = mesh_lip_gap(decode(model, u.stream, exact=False), lip_vertices(model)) * 1024 / model.fapu["MNS0"]
    t = u.speech.timings
    k = 0
    for i, lab in enumerate(t.labels):
        if lab == "_":
            continue
        fr = interval_frames(u.stream.times, t.start[i], t.end[i])
        assert rows[k]["label"] == lab and rows[k]["gap"] == pytest.approx(gap[fr].min(), abs=1e-3)
        k += 1


@pytest.mark.parametrize("lang", list(FAMILIES))
def test_language_matrix_on_the_default_model_mesh(lang, default_model):
    """say --lang LANG on the default model: every /p b m/ closes (inner-lip gap ≤ 20 MNS counts), every
    rounded vowel protrudes the lips (≥ 60 MNS forward), every labiodental tucks the lower lip behind the
    upper (≥ 40 MNS), and open vowels drop the chin more than close vowels (on average, by ≥ 40 MNS)."""
    _espeak()
    from mpeg4fa.quality.articulation import articulation_summary, mesh_articulation
    from mpeg4fa.speech.say import say

    model, cal = default_model
    u = say(samples()[lang], lang=lang, calibration=cal)
    rows = mesh_articulation(model, u.stream, u.speech.timings, u.phoneme_set)
    s = articulation_summary(rows, closure_bound=20.0, protrusion_bound=60.0, tuck_bound=40.0)
    assert s["bilabial"]["count"] >= 4 and s["bilabial"]["ok"] == s["bilabial"]["count"], rows
    assert s["rounded"]["count"] >= 1 and s["rounded"]["ok"] == s["rounded"]["count"], rows
    assert s["labiodental"]["ok"] == s["labiodental"]["count"], rows
    assert s["open_vowels"] >= 2 and s["close_vowels"] >= 2
    assert s["jaw_open"] > s["jaw_close"] + 40, s


def test_cli_say_lang_and_the_deprecated_voice(tmp_path):
    _espeak()
    out = tmp_path / "fr.fap"
    r = subprocess.run([CLI, "say", "Une pomme pour maman", "--lang", "fr", "-o", str(out), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0 and out.exists() and out.with_suffix(".wav").exists(), r.stderr
    assert json.loads(r.stdout)["phonemes"] >= 12 and r.stderr == ""
    r = subprocess.run([CLI, "say", "hola", "--voice", "es", "-o", str(tmp_path / "es.fap")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "warning: --voice is deprecated; use --lang" in r.stderr


def test_mbrola_pho_in_sampa_for_a_derived_language(tmp_path):
    """An MBROLA .pho (SAMPA) of German — X-SAMPA through facedefs/espeak_ipa.toml [xsampa], then IPA."""
    from mpeg4fa.quality import lipsync_quality
    from mpeg4fa.speech import read_timings

    pho = tmp_path / "t.pho"
    pho.write_text("_ 100\npf 90\nE 80\nr\\ 60\nt 60\nS 90\n2: 160\nn 70\nm 80\nU 90\nt 60\n6 120\n_ 100\n")
    t = read_timings(pho)
    de = load_phoneme_set("de")
    names = [p.name for p in __import__("mpeg4fa.speech.coarticulation", fromlist=["resolve"]).resolve(t, de)]
    assert names[1:12] == ["pf", "ɛ", "ɹ", "t", "ʃ", "øː", "n", "m", "ʊ", "t", "ɐ"]
    q = lipsync_quality(lipsync(t, lang="de"), t, lang="de")
    assert q["bilabial"]["count"] == 2 and q["bilabial"]["share"] == 1.0
    assert q["rounded"]["count"] == 2 and q["rounded"]["share"] == 1.0       # øː ʊ


def test_espeak_ng_ipa_text_parses_into_segments():
    """``espeak-ng -q --ipa`` output (the command-line tool) of several languages parses completely."""
    import shutil

    from mpeg4fa.speech.ipa import parse_ipa_text

    if shutil.which("espeak-ng") is None:
        optional("espeak", "the espeak-ng command is not installed")
    for lang in ("fr", "de", "ru", "hi", "ja", "ar", "sw", "cmn-latn-pinyin"):
        out = subprocess.run(["espeak-ng", "-q", "--ipa", "-v", lang, samples()[lang]], capture_output=True,
                             text=True, check=True).stdout
        words = parse_ipa_text(out)
        assert len(words) >= 4 and all(words), lang
    assert [s.base for s in parse_ipa_text("(en)hˈɛloʊ(fr) bɔ̃ʒˈuʁ")[1]] == ["b", "ɔ", "ʒ", "u", "ʁ"]
    with pytest.raises(ValueError, match="not IPA"):
        parse_ipa_text("bon@jour")


def test_languages_without_libespeak_come_from_the_recorded_list(monkeypatch):
    from mpeg4fa.speech import languages

    languages.known_languages.cache_clear()
    monkeypatch.setattr(languages, "espeak_voices", lambda: ())
    try:
        assert languages.resolve_language("de").voice == "de"
        assert languages.resolve_language("FR").code == "fr"          # case-insensitive
        with pytest.raises(languages.UnknownLanguageError, match="close matches: sw"):
            languages.resolve_language("swx")
    finally:
        languages.known_languages.cache_clear()
