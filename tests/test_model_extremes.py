"""The default face at every extreme (issue #19): each low-level FAP alone over the contact sheet's range
(±512 units, open_jaw 0..1080, ±40000 AU for rotations) and up to the largest value a real stream in
../shared/realdata sends, at half and full value, and every viseme and expression at full intensity (63):
triangle flips (all meshes), each skin triangle's principal stretches outside the lips' contact rim (bounds
0.3-2.5, which bound every edge's length ratio too), and skin vertices pushed into the teeth or an eyeball.
The worst figures are printed; a (frame, defect) outside the bounds fails unless it is in KNOWN, the measured
list of what the model still does wrong (docs/model.md "Extremes"), which may only shrink."""

from __future__ import annotations

from pathlib import Path

import pytest

import _fidelity as F
from _support import optional

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
LO, HI = F.STRETCH_BOUNDS

#: frame -> defects the model still shows there (measured on the model of this commit; docs/model.md
#: "Extremes: what is left"); the list may only shrink
KNOWN: dict[str, set[str]] = {
    **dict.fromkeys([
        "4@-512", "5@-512", "8@-512", "9@+512", "9@-256", "9@-512", "10@-512", "11@-512", "31@-256", "32@-256",
        "33@-256", "34@-256", "35@-256", "36@-256", "37@+512", "38@+512", "38@-512", "41@+256", "42@+256", "51@+512",
        "52@+512", "55@-512", "61@+256", "61@-256", "62@+256", "65@-256", "66@-256",
    ], {"compressed"}),
    **dict.fromkeys(["6@+512", "45@-512"], {"flip"}),
    **dict.fromkeys([
        "6@-256", "7@+256", "7@-256", "16@+256", "16@-256", "16@-512", "17@-256", "17@-512", "53@-256",
        "54@+256", "54@-256", "viseme 1", "viseme 7", "expression 3",
    ], {"inside"}),
    **dict.fromkeys([
        "17@+512", "18@-512", "19@+540", "20@+540", "21@+300", "21@+600", "22@+300", "22@+600", "39@+512", "67@+512",
        "68@-512", "expression 5",
    ], {"stretched"}),
    **dict.fromkeys([
        "31@-512", "32@-512", "33@-512", "34@-512", "35@-512", "36@-512", "41@+512", "42@+512",
    ], {"compressed", "flip"}),
    **dict.fromkeys(["27@+512", "28@+512", "53@-512", "54@-512"], {"compressed", "flip", "inside"}),
    **dict.fromkeys(["15@+512", "15@-512"], {"compressed", "flip", "inside", "stretched"}),
    **dict.fromkeys([
        "3@+1080", "19@+1080", "19@-1080", "20@+1080", "20@-1080", "63@+512", "63@-512", "64@+512", "64@-512",
        "65@-512", "66@-512", "68@+512",
    ], {"compressed", "flip", "stretched"}),
    **dict.fromkeys(["6@-512", "7@-512", "14@+256", "27@+256", "28@+256", "expression 1"], {"compressed", "inside"}),
    **dict.fromkeys([
        "14@+512", "15@+256", "15@-256", "21@-300", "21@-600", "22@-300", "22@-600", "viseme 6", "viseme 9",
        "viseme 10", "viseme 13", "viseme 14", "expression 4", "expression 6",
    ], {"compressed", "inside", "stretched"}),
    **dict.fromkeys([
        "3@+540", "18@+512", "19@-540", "20@-540", "31@+512", "32@+512", "33@+512", "34@+512", "35@+512", "36@+512",
        "61@+512", "61@-512", "62@+512", "62@-256", "62@-512",
    ], {"compressed", "stretched"}),
    **dict.fromkeys(["7@+512", "expression 2"], {"flip", "inside", "stretched"}),
    **dict.fromkeys(["40@+512", "65@+512", "66@+512"], {"flip", "stretched"}),
    **dict.fromkeys([
        "16@+512", "54@+512", "viseme 2", "viseme 3", "viseme 4", "viseme 5", "viseme 8", "viseme 11", "viseme 12",
    ], {"inside", "stretched"}),
}


def _frames(real):
    for n in range(3, 69):
        for v in F.extreme_values(n, real):
            yield f"{n}@{v:+.0f}", {n: v}
    for k in range(1, 15):
        yield f"viseme {k}", {"viseme": (k, 0, 63)}
    for k in range(1, 7):
        yield f"expression {k}", {"expression": (k, 63, 0, 0)}


@pytest.fixture(scope="module")
def results():
    import mpeg4fa

    if not REALDATA.is_dir():       # the grid reaches the largest value a real stream sends: it needs them
        optional("realdata", f"{REALDATA} is not there")
    model = mpeg4fa.load_model(None)
    real = F.real_maxima(REALDATA)
    q = F.Quality(model)
    return {name: q.measure(faps) for name, faps in _frames(real)}


def _defects(r) -> set[str]:
    out = set()
    if r["flips"]:
        out.add("flip")
    if r["stretch_min"] < LO:
        out.add("compressed")
    if r["stretch_max"] > HI:
        out.add("stretched")
    if r["inside"]:
        out.add("inside")
    return out


def test_every_extreme_is_clean(results, capsys):
    worst = {
        "flipped triangles": max(results.items(), key=lambda kv: kv[1]["flips"]),
        "smallest principal stretch": min(results.items(), key=lambda kv: kv[1]["stretch_min"]),
        "largest principal stretch": max(results.items(), key=lambda kv: kv[1]["stretch_max"]),
        "skin vertices in teeth/eyeballs": max(results.items(), key=lambda kv: kv[1]["inside"]),
    }
    keys = {"flipped triangles": "flips", "smallest principal stretch": "stretch_min",
            "largest principal stretch": "stretch_max", "skin vertices in teeth/eyeballs": "inside"}
    found = {name: d for name, r in results.items() if (d := _defects(r))}
    with capsys.disabled():
        print(f"\nextremes: {len(results)} frames, {len(found)} outside the bounds (stretch {LO}-{HI})")  # noqa: T201
        for label, (name, r) in worst.items():
            print(f"  worst {label}: {r[keys[label]]:.3g} at {name}")  # noqa: T201
        for name, d in found.items():
            r = results[name]
            print(f"  {name:14s} {','.join(sorted(d)):28s} flips {r['flips']:4d}  stretch "  # noqa: T201
                  f"{r['stretch_min']:.2f}-{r['stretch_max']:.2f}  inside {r['inside']} ({r['depth']:.1f} mm)")
    new = {name: d - KNOWN.get(name, set()) for name, d in found.items()}
    assert {k: v for k, v in new.items() if v} == {}


@pytest.mark.parametrize("fap", [48, 49, 50])
def test_head_rotation_bends_the_whole_neck(results, fap):
    """Head pitch, yaw and roll at ±0.4 rad (the sheet's cells): the neck bends over its whole length (neck_fade
    5 ES0), no neck triangle sheared flat or turned over (at 2.2 ES0 head roll flipped 19 triangles at the
    back of the neck and compressed them to 0.05, the diagonal stretch issue #19 names)."""
    for v in ("+40000", "-40000", "+20000", "-20000"):
        r = results[f"{fap}@{v}"]
        assert r["flips"] == 0 and LO <= r["stretch_min"] and r["stretch_max"] <= HI, (v, r)


@pytest.mark.parametrize("fap", [31, 32, 33, 34, 35, 36])
def test_a_raised_brow_leaves_no_crease_up_the_forehead(results, fap):
    """A brow raised alone to the sheet's +256 ENS (its texture moves 12.6 mm): the forehead above it is
    compressed evenly, no triangle below half its length, and the lid skin stretched at most 2.4x; raised to
    +512, no triangle turns over.  With the biharmonic (k = 2) fall-off the forehead kept a plateau and then
    creased 25 mm above the brow (smallest stretch 0.39-0.45: the diagonal smear of 31/32 on the contact
    sheet, issue #19), 33-36 stretched the lid 2.5-2.7x, and 8-17 triangles flipped at +512."""
    r = results[f"{fap}@+256"]
    assert r["flips"] == 0 and r["stretch_min"] > 0.5 and r["stretch_max"] < 2.4, r
    assert results[f"{fap}@+512"]["flips"] == 0, results[f"{fap}@+512"]

