"""Phoneme inventory (facedefs/phonemes*.toml): alphabet mappings, visemes, ranges, second language."""

from __future__ import annotations

import copy
import json
import tomllib

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.errors import ValidationError
from mpeg4fa.speech.phonemes import (ALPHABETS, language_files, load_phoneme_data, load_phoneme_set,
                                     phoneme_set_from_dict)


@pytest.fixture(scope="module")
def en():
    return load_phoneme_set("en")


def test_visemes_match_the_standard_table(en):
    # visemes.csv lists the phonemes of visemes 1..14 in SAMPA; every one must map to that viseme.
    checked = 0
    for v in spec.visemes():
        for sampa in v.phonemes:
            ph = en.lookup(sampa, "sampa")
            assert ph is not None, f"SAMPA {sampa} (viseme {v.number}) is not in the phoneme set"
            assert ph.viseme == v.number, (sampa, ph.name, ph.viseme, v.number)
            checked += 1
    assert checked >= 18


def test_no_name_collisions_within_an_alphabet():
    data, _ = load_phoneme_data("en")
    for alpha in ("espeak", "sampa", "arpabet"):
        seen: dict[str, str] = {}
        for name, row in data["phonemes"].items():
            for label in row.get(alpha, []):
                key = label.upper() if alpha == "arpabet" else label
                assert key not in seen, f"{alpha} {label!r} names both {seen[key]} and {name}"
                seen[key] = name


def test_alphabet_round_trip(en):
    for ph in en.phonemes.values():
        for alpha in ALPHABETS:
            if ph.names(alpha):
                assert en.lookup(en.name_in(ph.name, alpha), alpha) is ph


@pytest.mark.parametrize("label, alpha, ipa", [
    ("AH0", "arpabet", "ʌ"), ("uw1", "arpabet", "u"), ("DH", "arpabet", "ð"), ("D", "arpabet", "d"),
    ("D", "espeak", "ð"), ("t#", "espeak", "t"), ("@2", "espeak", "ə"), ("oU", "espeak", "oʊ"),
    ("{", "sampa", "æ"), ("@U", "sampa", "oʊ"), ("ʃ", "ipa", "ʃ"), ("uː", "ipa", "u"), ("_:", "espeak", "_"),
])
def test_lookup(en, label, alpha, ipa):
    assert en.lookup(label, alpha).name == ipa


def test_unknown_is_none_and_detect_alphabet(en):
    assert en.lookup("XYZ", "espeak") is None
    assert en.detect_alphabet(["HH", "AH0", "L", "OW1"]) == "arpabet"
    assert en.detect_alphabet(["h", "@", "l", "oU"]) == "espeak"


def test_espeak_fixture_mnemonics_all_map(en, realdata):
    for p in sorted((realdata / "speech").glob("*.json")):
        for ev in json.loads(p.read_text()):
            if ev["type"] == "phoneme":
                assert en.lookup(ev["phoneme"], "espeak") is not None, (p.name, ev["phoneme"])


def test_targets_are_inside_documented_ranges(en):
    for ph in en.phonemes.values():
        faps = ph.targets @ en.channel_matrix
        for f in np.flatnonzero(faps):
            lo, hi = spec.fap(int(f) + 1).documented_range
            assert lo <= faps[f] <= hi


def test_out_of_range_target_is_refused():
    data, _ = load_phoneme_data("en")
    bad = copy.deepcopy(data)
    bad["phonemes"]["p"]["targets"] = {"jaw": 5000.0}   # FAP 3 range is [0, 4 × 1080] (D10)
    with pytest.raises(ValidationError, match="FAP 3 = 5000"):
        phoneme_set_from_dict(bad)
    bad = copy.deepcopy(data)
    bad["phonemes"]["p"]["targets"] = {"lips": 1.0}
    with pytest.raises(ValidationError, match="unknown channel 'lips'"):
        phoneme_set_from_dict(bad)
    bad = copy.deepcopy(data)
    bad["phonemes"]["eɪ"]["split"] = [["nope", 1.0]]
    with pytest.raises(ValidationError, match="nope"):
        phoneme_set_from_dict(bad)


def test_files_are_plain_toml_in_the_facedefs_package():
    import importlib.resources
    from pathlib import Path

    try:
        base = importlib.resources.files("mpeg4fa._facedefs")
    except ModuleNotFoundError:
        base = Path(__file__).resolve().parents[1] / "facedefs"
    tomllib.loads((base / "phonemes.toml").read_text(encoding="utf-8"))
    assert {"en", "es"} <= set(language_files())


def test_second_language_spanish(en):
    es = load_phoneme_set("es")
    assert es.language == "es" and es.espeak_voice == "es"
    # espeak "a" is the English TRAP vowel æ but the Spanish open a
    assert en.lookup("a", "espeak").name == "æ"
    assert es.lookup("a", "espeak").name == "a"
    assert es.lookup("R2", "espeak").name == "r"
    assert es.lookup("B", "espeak").closure is None          # [β] is not a guaranteed closure
    assert es.lookup("b", "espeak").closure == "bilabial"
    assert es.lookup("oU", "espeak") is None                 # English mnemonics are not inherited
    assert es.param("engine", "full_duration") == 0.075
    assert es.channels == en.channels
    assert load_phoneme_set("es-419") is es


def test_unknown_language():
    with pytest.raises(ValidationError, match="available"):
        load_phoneme_set("xx")
