"""IPA labels -> articulatory descriptions -> phoneme rows of a :class:`~mpeg4fa.speech.phonemes.PhonemeSet`.

Every espeak-ng language works without a hand-written table: a phoneme's target comes from its IPA
description (``facedefs/ipa.toml``): place and manner of articulation and voicing for consonants, height,
backness and rounding for vowels, and the diacritics / modifier letters after a base (length, nasalisation,
voicing, labialisation ʷ, palatalisation ʲ, velarisation ˠ, pharyngealisation ˤ, aspiration ʰ, raised /
lowered / centralised, more / less rounded, compressed ᵝ, rhotic ˞, (non)syllabic).

:func:`parse_label` splits a label such as ``"tʃ"``, ``"ɔ̃"``, ``"bʰ"``, ``"aɪ"`` into :class:`Segment`
objects; :func:`derive_rows` turns them into phoneme-table rows (the layout of ``facedefs/phonemes.toml``
``[phonemes]`` entries: class, targets, dominance, viseme, rounded, split), which the phoneme set builds and
range-checks like its own.  Targets are in FAP units (MNS / MW counts, D1), heights 0 (close) .. 1 (open),
backness 0 (front) .. 1 (back).
"""

from __future__ import annotations

import functools
import tomllib
import unicodedata
from dataclasses import dataclass, field
from typing import Any

from ..errors import ValidationError


@dataclass
class Segment:
    """One base symbol with its diacritics: ``kind`` is ``"vowel"`` or ``"consonant"``; ``features`` the
    merged description (place/manner/voiced or height/back/round, plus the modifiers' keys); ``text`` the
    base followed by its modifiers (the part's phoneme name)."""

    base: str
    kind: str
    features: dict[str, Any] = field(default_factory=dict)
    text: str = ""


@functools.lru_cache(maxsize=1)
def ipa_table() -> dict[str, Any]:
    """``facedefs/ipa.toml`` as a dict (cached)."""
    from .._data import data_dir

    res = data_dir("facedefs") / "ipa.toml"
    try:
        return tomllib.loads(res.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:  # pragma: no cover - broken install
        raise ValidationError(f"cannot read ipa.toml: {exc}", source="ipa.toml") from None


def _char_items(label: str) -> list[str]:
    """Characters of ``label`` (NFC); a character no table names is replaced by its NFD pieces
    (``ä`` -> ``a`` + U+0308), so both composed and decomposed spellings parse."""
    tab = ipa_table()
    known = set(tab["consonants"]) | set(tab["vowels"]) | set(tab["modifiers"]) | set(tab["ignore"]["symbols"])
    out: list[str] = []
    for ch in unicodedata.normalize("NFC", label):
        if ch in known:
            out.append(ch)
        else:
            out.extend(unicodedata.normalize("NFD", ch))
    return out


def is_pause_label(label: str) -> bool:
    """True for the labels ``ipa.toml`` lists as silence."""
    return label.strip() in ipa_table()["ignore"]["pause"]


def is_modifier_label(label: str) -> bool:
    """True when ``label`` holds only diacritics, modifier letters and ignored marks (no base): espeak-ng
    sends some as events of their own (``ʲ``); they continue the phoneme before them."""
    tab = ipa_table()
    allowed = set(tab["modifiers"]) | set(tab["ignore"]["symbols"]) | {":"}
    items = _char_items(label)
    return bool(items) and all(c in allowed for c in items)


def parse_label(label: str) -> list[Segment] | None:
    """The segments of IPA ``label`` (None when a character is not IPA or no base is found).

    Stress marks, tone letters and digits, tie bars and syllable marks are ignored; ``:`` is read as
    ``ː``.  A modifier before any base is an error (None)."""
    tab = ipa_table()
    cons, vows, mods = tab["consonants"], tab["vowels"], tab["modifiers"]
    ignore = set(tab["ignore"]["symbols"])
    segs: list[Segment] = []
    for ch in _char_items(label.replace(":", "ː")):
        if ch in ignore:
            continue
        if ch in cons:
            segs.append(Segment(ch, "consonant", dict(cons[ch]), ch))
        elif ch in vows:
            segs.append(Segment(ch, "vowel", dict(vows[ch]), ch))
        elif ch in mods:
            if not segs:
                return None
            seg = segs[-1]
            for k, v in mods[ch].items():
                if k in ("height", "back"):
                    seg.features[k] = float(seg.features.get(k, 0.0)) + float(v)
                else:
                    seg.features[k] = v
            seg.text += ch
        else:
            return None
    return segs or None


def parse_ipa_text(text: str) -> list[list[Segment]]:
    """Segments of each word of an IPA transcription such as ``espeak-ng -q --ipa`` prints (words split at
    white space; espeak-ng's language switches ``(en)`` … ``(fr)`` removed; stress and tone marks ignored).
    A word with a non-IPA character raises ValueError naming it."""
    import re

    out = []
    for word in re.sub(r"\([A-Za-z-]+\)", " ", text).split():
        segs = parse_label(word)
        if segs is None:
            bad = next((c for c in _char_items(word) if c not in _known()), word)
            raise ValueError(f"not IPA: {bad!r} in {word!r}")
        out.append(segs)
    return out


def _known() -> set[str]:
    tab = ipa_table()
    return (set(tab["consonants"]) | set(tab["vowels"]) | set(tab["modifiers"]) | set(tab["ignore"]["symbols"])
            | {":"})


def canonical(label: str) -> str | None:
    """The label without ignored marks (stress, tones, ties): the derived phoneme's name."""
    segs = parse_label(label)
    # NFC: combining marks in canonical order (U+0318 before U+0303), so that canonical(canonical(x)) == canonical(x)
    return None if segs is None else unicodedata.normalize("NFC", "".join(s.text for s in segs))


def _clamp(x: float, lo: float = 0.0, hi: float = 1.0) -> float:
    return min(hi, max(lo, x))


def vowel_row(seg: Segment) -> dict[str, Any]:
    """Phoneme row of a vowel segment (see ``[derive.vowel]``)."""
    p = ipa_table()["derive"]["vowel"]
    f = seg.features
    h = _clamp(float(f.get("height", 0.5)))
    b = _clamp(float(f.get("back", 0.5)))
    if f.get("centralized"):
        b = 0.5 + (b - 0.5) * 0.4
    rounded = bool(f.get("round")) and not f.get("compressed")
    t: dict[str, float] = {"jaw": p["jaw_close"] + (p["jaw_open"] - p["jaw_close"]) * h,
                           "ulip": -(p["ulip_close"] + p["ulip_per_height"] * h)}
    d: dict[str, float] = {}
    if f.get("compressed"):
        t.update(protrude=p["compressed_protrude"], stretch=p["compressed_stretch"], llip=p["compressed_llip"])
    elif rounded:
        k = p["front_round_factor"] + (1 - p["front_round_factor"]) * b
        k *= p["more_round"] if f.get("more_round") else p["less_round"] if f.get("less_round") else 1.0
        t["protrude"] = (p["protrude_close"] + (p["protrude_open"] - p["protrude_close"]) * h) * k
        t["stretch"] = -(p["narrow_close"] + (p["narrow_open"] - p["narrow_close"]) * h) * k
        t["llip"] = p["llip_close"] + (p["llip_open"] - p["llip_close"]) * h
        d.update(protrude=p["dominance_round_protrude"] + 0.2 * (1 - h),
                 stretch=p["dominance_round_stretch"] + 0.2 * (1 - h), llip=p["dominance_round_llip"] + 0.1 * (1 - h))
    else:
        t["stretch"] = p["spread"] * (1 - b) * (1 - p["spread_open_loss"] * h)
        t["corner"] = p["corner"] * (1 - b) * (1 - h)
        t["tbody"] = p["tbody_front"] * (1 - b) * (1 - h)
        d["stretch"] = max(0.6, p["dominance_spread"] * (1 - h))
    if f.get("nasal"):
        t["jaw"] *= p["nasal_jaw"]
    if f.get("rhotic"):
        t["protrude"] = t.get("protrude", 0.0) + p["rhotic_protrude"]
        t["stretch"] = t.get("stretch", 0.0) + p["rhotic_stretch"]
        t["ttip"] = p["rhotic_ttip"]
    if seg.base in ("ə", "ɐ", "ᵻ", "ɘ") and not rounded:
        s = p["schwa_dominance"]
        d.update(default=0.7 * s, jaw=1.0 * s, ulip=0.8 * s, llip=0.8 * s)
    if rounded:
        vis = 14 if h < 0.3 else 13
    elif h >= p["viseme_open_from"]:
        vis = 10
    elif h <= p["viseme_close_to"] and b < 0.5:
        vis = 12
    else:
        vis = 11
    return {"class": "vowel", "targets": {k: round(v, 3) for k, v in t.items()}, "dominance": d,
            "viseme": vis, "rounded": rounded, "features": dict(f, kind="vowel")}


def consonant_row(seg: Segment, classes: dict[str, Any]) -> dict[str, Any]:
    """Phoneme row of a consonant segment (``[derive.place.*]``, ``[derive.manner]``,
    ``[derive.secondary]``), starting from the targets of the class the place gives (``classes``: the
    phoneme set's ``[classes]``)."""
    dv = ipa_table()["derive"]
    f = seg.features
    place, manner = str(f.get("place")), str(f.get("manner"))
    key = place
    if place == "bilabial" and manner in ("fricative", "approximant"):
        key = "bilabial_fricative"
    elif manner == "sibilant" and place in ("alveolar", "retroflex"):
        key = f"{place}_sibilant"
    prow = dv["place"][key]
    cls = prow["class"]
    t = dict(classes.get(cls, {}).get("targets", {}))
    t.update(prow.get("targets", {}))
    d: dict[str, float] = {}
    adj = dv["manner"].get(manner, {})
    if "jaw" in adj:
        t["jaw"] = t.get("jaw", 0.0) + adj["jaw"]
    if "ttip" in adj and "ttip" in t:
        t["ttip"] *= adj["ttip"]
    sec = dv["secondary"]
    if f.get("voiced") and manner in ("plosive", "fricative", "sibilant", "lateral_fricative"):
        t["jaw"] = t.get("jaw", 0.0) + sec["voiced_jaw"]
    rounded = bool(prow.get("rounded", False))
    for feat in ("labialized", "palatalized", "velarized", "pharyngealized", "aspirated"):
        if f.get(feat):
            for ch, v in sec[feat].items():
                t[ch] = t.get(ch, 0.0) + v
    if f.get("labialized"):
        rounded = True
        d.update(protrude=sec["labialized_dominance"], stretch=0.8 * sec["labialized_dominance"])
    vis = int(prow.get("viseme", 0))
    if place == "alveolar" and manner in ("nasal", "lateral"):
        vis = 8
    elif manner in ("trill", "approximant") and place in ("alveolar", "retroflex", "uvular"):
        vis = 9
    return {"class": cls, "targets": {k: round(float(v), 3) for k, v in t.items()}, "dominance": d,
            "viseme": vis, "rounded": rounded, "features": dict(f, kind="consonant")}


def derive_rows(label: str, classes: dict[str, Any]) -> tuple[str, dict[str, dict[str, Any]]] | None:
    """(phoneme name, {name: row}) for IPA ``label``: one row for a simple label; for several segments a
    row per part plus the label's own row with ``split`` (shares from ``[derive.split]``).  None when
    ``label`` is not IPA."""
    segs = parse_label(label)
    if segs is None:
        return None
    rows = {s.text: vowel_row(s) if s.kind == "vowel" else consonant_row(s, classes) for s in segs}
    name = "".join(s.text for s in segs)
    if len(segs) == 1:
        return name, rows
    sp = ipa_table()["derive"]["split"]
    kinds = [s.kind for s in segs]
    if len(segs) == 2 and kinds == ["consonant", "consonant"]:
        shares = list(sp["affricate"])
    elif len(segs) == 2 and kinds == ["vowel", "vowel"]:
        shares = list(sp["diphthong"])
    else:
        shares = [1.0] * len(segs)
    for i, s in enumerate(segs):
        if s.kind == "vowel" and s.features.get("nonsyllabic"):
            shares[i] = sp["glide"] * (sum(shares) / len(shares))
    parts = [rows[s.text] for s in segs]
    if any(r["class"] == "bilabial" for r in parts):
        cls = "bilabial"
    elif any(r["class"] == "labiodental" for r in parts):
        cls = "labiodental"
    elif all(k == "vowel" for k in kinds):
        cls = "vowel"
    else:
        cls = parts[-1]["class"]
    main = next((r for r in parts if r["class"] == cls), parts[-1])
    rows[name] = {"class": cls, "targets": dict(main["targets"]), "dominance": dict(main["dominance"]),
                  "viseme": main["viseme"], "rounded": any(r["rounded"] for r in parts),
                  "split": [[s.text, round(sh / sum(shares), 4)] for s, sh in zip(segs, shares)],
                  "features": {"kind": "sequence", "parts": [s.text for s in segs]}}
    return name, rows


def vowel_height(features: dict[str, Any] | None) -> float | None:
    """Height 0 (close) .. 1 (open) of a derived vowel's features (None for non-vowels)."""
    if not features or features.get("kind") != "vowel":
        return None
    return _clamp(float(features.get("height", 0.5)))
