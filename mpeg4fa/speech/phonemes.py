"""Phoneme inventory: espeak-ng / IPA / ARPAbet / SAMPA names, MPEG-4 visemes and articulatory targets.

The data lives in ``facedefs/phonemes.toml`` (English) and ``facedefs/phonemes_<lang>.toml`` (other
languages, which ``extends`` English and change only what differs).  They ship in the wheel as the package
``mpeg4fa._facedefs`` and are read with :mod:`importlib.resources`.

A :class:`PhonemeSet` holds, per phoneme (keyed by its IPA symbol), the class, the viseme number (0..14,
``visemes.csv``), the names in each alphabet, and the target and dominance of every articulatory channel
(channel values are in the units of the FAPs they drive: MNS / MW counts, D1).
"""

from __future__ import annotations

import functools
import re
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ValidationError
from .languages import language_files, resolve_language  # noqa: F401  (re-exported: mpeg4fa.speech.language_files)

ALPHABETS = ("ipa", "espeak", "sampa", "arpabet")
#: classes whose phonemes get a guaranteed lip gesture (rules.bilabial / rules.labiodental)
CLOSURE_CLASSES = ("bilabial", "labiodental")
_ARPA_STRESS = re.compile(r"^([A-Za-z]+)[0-2]$")


@dataclass(frozen=True, eq=False)
class Phoneme:
    """One phoneme of a :class:`PhonemeSet`.

    targets, dominance: (C,) float64 over ``PhonemeSet.channels`` (targets in FAP units, dominance ≥ 0).
    split: diphthong parts ``((phoneme name, share of the interval), ...)``; empty for simple phonemes.
    """

    name: str
    cls: str
    viseme: int
    espeak: tuple[str, ...]
    sampa: tuple[str, ...]
    arpabet: tuple[str, ...]
    ipa: tuple[str, ...]
    rounded: bool
    targets: np.ndarray
    dominance: np.ndarray
    split: tuple[tuple[str, float], ...] = ()
    #: the IPA description of a phoneme derived from its label (:mod:`mpeg4fa.speech.ipa`), else None
    features: dict[str, Any] | None = None

    @property
    def is_vowel(self) -> bool:
        return self.cls == "vowel"

    @property
    def is_pause(self) -> bool:
        return self.cls == "pause"

    @property
    def closure(self) -> str | None:
        """``"bilabial"``, ``"labiodental"`` or None."""
        return self.cls if self.cls in CLOSURE_CLASSES else None

    def names(self, alphabet: str) -> tuple[str, ...]:
        """Names in ``alphabet`` (``"ipa"`` includes the canonical name first)."""
        if alphabet == "ipa":
            return (self.name,) + self.ipa
        return getattr(self, alphabet)


class PhonemeSet:
    """The phonemes, channels, engine parameters and rules of one language (see module docstring).

    channels: channel names in order; channel_matrix: (C, 68) float64 gains, FAP value = channels @ matrix
    (column i = FAP i+1).  engine / rules: the ``[engine]`` and ``[rules.*]`` tables as dicts.
    """

    def __init__(self, data: dict[str, Any], source: str) -> None:
        from .. import spec

        self.source = source
        meta = data.get("meta", {})
        self.language: str = str(meta.get("language", "?"))
        self.espeak_voice: str = str(meta.get("espeak_voice", self.language))
        self.description: str = str(meta.get("description", ""))
        chans = data.get("channels")
        if not isinstance(chans, dict) or not chans:
            raise ValidationError("[channels] table is missing or empty", source=source)
        self.channels: tuple[str, ...] = tuple(chans)
        self.channel_matrix = np.zeros((len(self.channels), 68), np.float64)
        for c, (name, row) in enumerate(chans.items()):
            faps, gains = row.get("faps", []), row.get("gains", [])
            if len(faps) != len(gains):
                raise ValidationError(f"channels.{name}: {len(faps)} faps but {len(gains)} gains", source=source)
            for f, g in zip(faps, gains):
                if not (isinstance(f, int) and 3 <= f <= 68):
                    raise ValidationError(f"channels.{name}: FAP {f!r} is not a low-level FAP 3..68", source=source)
                self.channel_matrix[c, f - 1] += _finite(g, f"channels.{name}.gains", source)
        self.engine: dict[str, Any] = dict(data.get("engine", {}))
        self.rules: dict[str, dict[str, Any]] = {k: dict(v) for k, v in data.get("rules", {}).items()}
        from .ipa import ipa_table

        classes = dict(ipa_table().get("classes", {})) | dict(data.get("classes", {}))
        self._classes = classes
        #: phonemes not in the table are derived from their IPA description (meta.derive_ipa, default on)
        self.derive_ipa: bool = bool(meta.get("derive_ipa", True))
        #: espeak-ng phoneme events of this language are IPA (sets derived from IPA) or mnemonics
        self.events: str = str(meta.get("events", "mnemonic"))
        self._espeak_ipa: dict[str, str] = {}
        self._xsampa_ipa: dict[str, str] = {}
        if meta.get("espeak_ipa_table", False):
            self._espeak_ipa = _espeak_ipa_table()
            self._xsampa_ipa = _espeak_ipa_table("xsampa")
        self.phonemes: dict[str, Phoneme] = {}
        for name, row in data.get("phonemes", {}).items():
            self.phonemes[name] = self._make_phoneme(name, row, classes, source)
        for ph in self.phonemes.values():
            for part, share in ph.split:
                if part not in self.phonemes or self.phonemes[part].split:
                    raise ValidationError(f"phonemes.{ph.name}.split: part {part!r} is not a simple phoneme "
                                          "of this set", source=source)
                if not 0 < share <= 1:
                    raise ValidationError(f"phonemes.{ph.name}.split: share {share} is outside (0, 1]",
                                          source=source)
        self._check_ranges(spec)
        self._lookup: dict[str, dict[str, str]] = {a: {} for a in ALPHABETS}
        for ph in self.phonemes.values():
            for a in ALPHABETS:
                for label in ph.names(a):
                    key = label.upper() if a == "arpabet" else label
                    self._lookup[a].setdefault(key, ph.name)
        for label, target in data.get("espeak_map", {}).items():
            if target not in self.phonemes and self.derive_ipa:
                derived = self.derive(target)
                target = derived.name if derived is not None else target
            if target not in self.phonemes:
                raise ValidationError(f"espeak_map.{label}: unknown phoneme {target!r}", source=source)
            self._lookup["espeak"][label] = target
        pause = next((p for p in self.phonemes.values() if p.is_pause), None)
        if pause is None:
            raise ValidationError("no phoneme of class 'pause'", source=source)
        self.pause: Phoneme = pause

    # -- construction --------------------------------------------------------------------------------------
    def _make_phoneme(self, name: str, row: dict, classes: dict, source: str) -> Phoneme:
        cls = str(row.get("class"))
        if cls not in classes:
            raise ValidationError(f"phonemes.{name}: unknown class {cls!r}", source=source)
        crow = classes[cls]
        targets = np.zeros(len(self.channels))
        dominance = np.zeros(len(self.channels))
        for key, table, arr in (("targets", crow.get("targets", {}), targets),
                                ("targets", row.get("targets", {}), targets)):
            for ch, v in table.items():
                arr[self._channel(ch, f"phonemes.{name}.{key}", source)] = _finite(v, f"{name}.{key}.{ch}", source)
        for table in (crow.get("dominance", {}), row.get("dominance", {})):
            if "default" in table:
                dominance[:] = _finite(table["default"], f"{name}.dominance.default", source)
        for table in (crow.get("dominance", {}), row.get("dominance", {})):
            for ch, v in table.items():
                if ch != "default":
                    dominance[self._channel(ch, f"phonemes.{name}.dominance", source)] = _finite(
                        v, f"{name}.dominance.{ch}", source)
        if (dominance < 0).any():
            raise ValidationError(f"phonemes.{name}: dominances must be >= 0", source=source)
        viseme = row.get("viseme", 0)
        if not (isinstance(viseme, int) and 0 <= viseme <= 14):
            raise ValidationError(f"phonemes.{name}.viseme = {viseme!r} is outside 0..14", source=source)

        def names(key: str) -> tuple[str, ...]:
            v = row.get(key, [])
            return tuple(str(x) for x in ([v] if isinstance(v, str) else v))

        split = tuple((str(p), float(s)) for p, s in row.get("split", []))
        feats = row.get("features")
        return Phoneme(name=name, cls=cls, viseme=viseme, espeak=names("espeak"), sampa=names("sampa"),
                       arpabet=names("arpabet"), ipa=names("ipa"), rounded=bool(row.get("rounded", False)),
                       targets=targets, dominance=dominance, split=split,
                       features=dict(feats) if isinstance(feats, dict) else None)

    def _channel(self, ch: str, where: str, source: str) -> int:
        try:
            return self.channels.index(ch)
        except ValueError:
            raise ValidationError(f"{where}: unknown channel {ch!r} (channels: {', '.join(self.channels)})",
                                  source=source) from None

    def _check_ranges(self, spec: Any, phonemes: list[Phoneme] | None = None) -> None:
        """Every target, through the channel gains, must lie inside each FAP's documented range (D10)."""
        for ph in (self.phonemes.values() if phonemes is None else phonemes):
            faps = ph.targets @ self.channel_matrix
            for f in np.flatnonzero(faps):
                lo, hi = spec.fap(int(f) + 1).documented_range
                if not lo <= faps[f] <= hi:
                    raise ValidationError(
                        f"phonemes.{ph.name}: targets give FAP {f + 1} = {faps[f]:g}, outside its documented "
                        f"range [{lo:g}, {hi:g}] (D10)", source=self.source)

    # -- IPA derivation -----------------------------------------------------------------------------------
    def derive(self, label: str) -> Phoneme | None:
        """The phoneme of IPA ``label`` derived from its description (``facedefs/ipa.toml``,
        :mod:`mpeg4fa.speech.ipa`), added to this set (with its split parts); None when ``label`` is not
        IPA.  Labels ``ipa.toml`` lists as silence give the pause."""
        from .. import spec
        from .ipa import derive_rows, is_pause_label

        if is_pause_label(label):
            return self.pause
        got = derive_rows(label, self._classes)
        if got is None:
            return None
        name, rows = got
        if name in self.phonemes:
            self._lookup["ipa"].setdefault(label, name)
            return self.phonemes[name]
        new = []
        for n, row in sorted(rows.items(), key=lambda kv: "split" in kv[1]):   # parts before the sequence
            if n not in self.phonemes:
                self.phonemes[n] = self._make_phoneme(n, row, self._classes, self.source)
                new.append(self.phonemes[n])
        self._check_ranges(spec, new)
        for ph in new:
            self._lookup["ipa"].setdefault(ph.name, ph.name)
        self._lookup["ipa"].setdefault(label, name)
        return self.phonemes[name]

    def _derived(self, label: str, alphabet: str) -> Phoneme | None:
        if not self.derive_ipa:
            return None
        if alphabet in ("espeak", "auto") and self._espeak_ipa:
            stripped, suffix = label, ""
            while len(stripped) > 1 and stripped[-1] in "~:;":
                suffix = stripped[-1] + suffix
                stripped = stripped[:-1]
            key = stripped
            while key not in self._espeak_ipa and len(key) > 1 and key[-1] in "#/-0123456789|":
                key = key[:-1]
            if key in self._espeak_ipa:
                ipa = self._espeak_ipa[key] + suffix.replace("~", "\u0303").replace(";", "ʲ").replace(":", "ː")
                ph = self.derive(ipa)
                if ph is not None:
                    return ph
        if alphabet in ("sampa", "auto") and self._xsampa_ipa:
            xs = _xsampa_to_ipa(label, self._xsampa_ipa)
            ph = self.derive(xs) if xs is not None else None
            if ph is not None or alphabet == "sampa":
                return ph
        if alphabet in ("ipa", "espeak", "auto"):
            return self.derive(label)
        return None

    # -- lookups ------------------------------------------------------------------------------------------
    def lookup(self, label: str, alphabet: str = "auto", derive: bool = True) -> Phoneme | None:
        """The phoneme named ``label`` in ``alphabet`` (or None).

        ``"auto"`` tries IPA, espeak, SAMPA, ARPAbet in that order.  ARPAbet stress digits (``AH0``) are
        stripped; espeak variant marks (trailing ``#``, ``/``, ``-``, digits) are dropped when the exact
        mnemonic is unknown.  With ``derive`` (and the set's ``derive_ipa``), a label no alphabet names is
        derived from its IPA description (:meth:`derive`; espeak-ng mnemonics through
        ``facedefs/espeak_ipa.toml`` in sets derived from IPA).
        """
        ph = self._lookup_table(label, alphabet)
        if ph is None and derive:
            ph = self._derived(label, alphabet)
        return ph

    def _lookup_table(self, label: str, alphabet: str) -> Phoneme | None:
        alphabets = ALPHABETS if alphabet == "auto" else (alphabet,)
        for a in alphabets:
            if a not in self._lookup:
                raise ValueError(f"unknown alphabet {a!r}; expected one of {', '.join(ALPHABETS)} or auto")
            table = self._lookup[a]
            if a == "arpabet":
                m = _ARPA_STRESS.match(label)
                key = (m.group(1) if m else label).upper()
                if key in table:
                    return self.phonemes[table[key]]
                continue
            if label in table:
                return self.phonemes[table[label]]
            if a == "espeak":
                stripped = label
                while len(stripped) > 1 and stripped[-1] in "#/-0123456789;|":
                    stripped = stripped[:-1]
                    if stripped in table:
                        return self.phonemes[table[stripped]]
        return None

    def detect_alphabet(self, labels: list[str]) -> str:
        """The alphabet that names the most of ``labels`` (ARPAbet first when they are all upper case)."""
        order = list(ALPHABETS)
        real = [x for x in labels if x.strip()]
        if real and all(x.upper() == x and any(c.isalpha() for c in x) for x in real):
            order = ["arpabet"] + [a for a in order if a != "arpabet"]
        best, best_n = order[0], -1
        for derive in (False, True):
            for a in order:
                n = sum(self.lookup(x, a, derive=derive) is not None for x in real)
                if n > best_n:
                    best, best_n = a, n
            if best_n > 0:
                break
        return best

    def name_in(self, name: str, alphabet: str) -> str:
        """The first name of phoneme ``name`` in ``alphabet`` (the IPA name when it has none)."""
        ph = self.phonemes[name]
        names = ph.names(alphabet)
        return names[0] if names else ph.name

    def viseme(self, label: str, alphabet: str = "auto") -> int:
        """MPEG-4 viseme number 0..14 of ``label`` (KeyError when unknown)."""
        ph = self.lookup(label, alphabet)
        if ph is None:
            raise KeyError(label)
        return ph.viseme

    def param(self, section: str, key: str, default: float | bool | None = None) -> Any:
        """``[engine].key`` (section ``"engine"``) or ``[rules.section].key``."""
        table = self.engine if section == "engine" else self.rules.get(section, {})
        return table.get(key, default)

    def __repr__(self) -> str:
        return f"PhonemeSet({self.language!r}, {len(self.phonemes)} phonemes, {len(self.channels)} channels)"


_XSAMPA_SUFFIX = {":": "ː", "~": "\u0303", "_h": "ʰ", "_w": "ʷ", "'": "ʲ", "_j": "ʲ", "=": "\u0329"}


def _xsampa_to_ipa(label: str, table: dict[str, str]) -> str | None:
    """X-SAMPA ``label`` -> IPA by longest match from the left (``table``) plus suffix marks; None when a
    piece is unknown."""
    out, i = [], 0
    while i < len(label):
        for n in (3, 2, 1):
            piece = label[i:i + n]
            if len(piece) == n and piece in table:
                out.append(table[piece])
                i += n
                break
            if len(piece) == n and piece in _XSAMPA_SUFFIX and out:
                out.append(_XSAMPA_SUFFIX[piece])
                i += n
                break
        else:
            return None
    return "".join(out)


def _finite(v: Any, where: str, source: str) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValidationError(f"{where}: {v!r} is not a number", source=source) from None
    if not np.isfinite(x):
        raise ValidationError(f"{where}: {v!r} is not finite", source=source)
    return x


def _facedefs_dir():
    """The ``facedefs/`` data folder (:func:`mpeg4fa._data.data_dir`)."""
    from .._data import data_dir

    return data_dir("facedefs")


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if k in ("extends", "espeak_inherit"):
            continue
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _read_toml(name: str) -> tuple[dict, str]:
    res = _facedefs_dir() / name
    try:
        text = res.read_text(encoding="utf-8")
    except (FileNotFoundError, OSError):
        raise ValidationError(f"no phoneme set file {name} in mpeg4fa._facedefs") from None
    try:
        return tomllib.loads(text), name
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"{name}: {exc}") from None


@functools.lru_cache(maxsize=2)
def _espeak_ipa_table(section: str = "map") -> dict[str, str]:
    """``facedefs/espeak_ipa.toml``: espeak-ng mnemonics (``map``) or X-SAMPA (``xsampa``) -> IPA."""
    data, _ = _read_toml("espeak_ipa.toml")
    return {str(k): str(v) for k, v in data.get(section, {}).items()}


def generic_data(lang: str = "ipa", voice: str | None = None) -> dict:
    """Phoneme-set data for a language without a hand-written table: the channels, engine, rules and
    classes of ``phonemes.toml``, only the pause as a phoneme; every other phoneme is derived from its IPA
    label (``facedefs/ipa.toml``); espeak-ng events are requested in IPA."""
    en, _ = _read_toml("phonemes.toml")
    pause = dict(en["phonemes"]["_"])
    return {"meta": {"language": lang, "espeak_voice": voice or lang, "derive_ipa": True, "events": "ipa",
                     "espeak_ipa_table": True,
                     "description": f"{lang}: phonemes derived from their IPA description (facedefs/ipa.toml)"},
            "channels": en["channels"], "engine": en.get("engine", {}), "rules": en.get("rules", {}),
            "classes": en.get("classes", {}), "phonemes": {"_": pause}}


def load_phoneme_data(lang: str) -> tuple[dict, str]:
    """The merged TOML data of language ``lang`` and its file name (``extends`` resolved; ``"ipa"`` is
    :func:`generic_data`)."""
    if lang == "ipa":
        return generic_data(), "ipa.toml"
    name = "phonemes.toml" if lang in ("en", "") else f"phonemes_{lang}.toml"
    data, src = _read_toml(name)
    base = data.get("extends")
    if base:
        if base == lang:
            raise ValidationError(f"{src}: extends itself")
        base_data, _ = load_phoneme_data(str(base))
        if not data.get("espeak_inherit", True):
            for row in base_data.get("phonemes", {}).values():
                row.pop("espeak", None)
            base_data.pop("espeak_map", None)
        data = _merge(base_data, data)
    return data, src


def load_phoneme_set(lang: str = "en") -> PhonemeSet:
    """The :class:`PhonemeSet` of language ``lang``: a hand-written ``phonemes_<lang>.toml`` (``en``,
    ``es``, per-language overrides that ``extends = "ipa"``), else — for any language espeak-ng speaks
    (:func:`mpeg4fa.speech.languages.resolve_language`; an unknown code is an UnsupportedError listing the
    close matches) — a set whose phonemes are derived from their IPA description.

    Also accepts an espeak voice name such as ``"en-us"`` or ``"es-419"`` (the part before ``-`` when no
    file matches the whole name).
    """
    avail = language_files()
    if lang not in avail and lang.split("-")[0] in avail:
        lang = lang.split("-")[0]
    if lang == "ipa":
        return _load_cached("ipa", None)
    if lang not in avail:
        info = resolve_language(lang)
        return _load_cached(info.code, info.voice)
    return _load_cached(lang, None)


@functools.lru_cache(maxsize=64)
def _load_cached(lang: str, voice: str | None) -> PhonemeSet:
    if voice is not None:
        return PhonemeSet(generic_data(lang, voice), f"ipa.toml ({lang})")
    data, src = load_phoneme_data(lang)
    return PhonemeSet(data, src)


def phoneme_set_from_dict(data: dict[str, Any], source: str = "<dict>") -> PhonemeSet:
    """A :class:`PhonemeSet` from already parsed TOML data (for tuning experiments and tests)."""
    return PhonemeSet(data, source)
