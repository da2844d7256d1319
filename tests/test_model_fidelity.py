"""FAPU fidelity of the default face (issue #19): every translational low-level FAP alone, at |v| <= 200 units,
moves its own feature point by v x FAPU along its faps.csv direction within +-20 %, in both directions of a
bidirectional FAP; the documented exceptions (physically impossible motions only) are listed in EXCEPTIONS with
the combination that is tested instead.  Expected values: faps.csv (fdp_point, units, positive_motion) and D1
(FAPU = distance / 1024), measured through the project's own decoder (``deform_frame``).  The printed table is
the one in docs/model.md ("FAPU fidelity")."""

from __future__ import annotations

import numpy as np
import pytest

import _fidelity as F
from mpeg4fa import spec

LO, HI = 0.8, 1.2
VALUES = (100.0, 200.0)
_PRESS_UP = (4, 8, 9, 51, 55, 56)       # upper-lip FAPs: positive presses the upper lip into the lower one
_PRESS_LO = (5, 10, 11, 52, 57, 58)     # lower-lip FAPs: positive presses the lower lip into the upper one
_CORNERS = (6, 7, 12, 13, 53, 54, 59, 60)
#: (fap, sign) -> (|value| above which it applies, why the FAP alone cannot move its point by v x FAPU there);
#: the tests below check what replaces it
EXCEPTIONS: dict[tuple[int, int], tuple[float, str]] = {
    **{(f, +1): (0, "the neutral lips touch: pressing one lip into the other goes at half rate beyond 24 units and "
                "pushes the other lip (tested instead: a lip pair opens by exactly the sum of its values; the "
                "lips never cross)") for f in _PRESS_UP + _PRESS_LO},
    **{(f, s): (0, "the inner and outer lip corner (2.4/8.3, 2.5/8.4) are one commissure 1.3 mm apart: one cannot "
               "move 10 mm without the other (tested instead: the inner and outer FAP at the same value move "
               "both points by v x FAPU; real streams send them together)") for f in _CORNERS for s in (1, -1)},
    (45, +1): (0, "the tongue tip rests behind the closed lips: thrust forward it rises to the lip opening as "
                  "it advances (tested instead: it moves v x MW along its path)"),
    **{(f, s): (100, "an eyeball sits in its orbit: beyond 100 ES (6.2 mm) in depth it would leave the lids or "
                     "sink through the socket, so the thrust saturates there (full rate up to +-100, checked in "
                     "the table)") for f in (27, 28) for s in (1, -1)},
}


@pytest.fixture(scope="module")
def model():
    import mpeg4fa

    return mpeg4fa.load_model(None)


@pytest.fixture(scope="module")
def where(model):
    return F.fp_where(model)


@pytest.fixture(scope="module")
def table(model):
    return F.fidelity_table(model, VALUES)


def test_every_translational_fap_moves_its_point_by_its_value_in_fapu(table, capsys):
    with capsys.disabled():
        print("\nFAPU fidelity: own feature point displacement / (value x FAPU) along faps.csv's direction")  # noqa: T201
        print(F.format_table(table))  # noqa: T201
    assert len(table) == 56          # 66 low-level FAPs less 23-26, 29, 30, 47, 48-50
    bad, excused = {}, {}
    for n, row in table.items():
        for v, r in row.items():
            key = (n, 1 if v > 0 else -1)
            if not LO <= r <= HI:
                ok = key in EXCEPTIONS and abs(v) > EXCEPTIONS[key][0]
                (excused if ok else bad)[(n, v)] = round(r, 3)
    with capsys.disabled():
        inside = [r for row in table.values() for r in row.values() if LO <= r <= HI]
        print(f"{len(inside)} of {sum(map(len, table.values()))} (FAP, value) pairs within {LO}-{HI}; "  # noqa: T201
              f"documented exceptions: {sorted({k[0] for k in excused})}")
    assert bad == {}
    # an exception is never a taste choice: each listed direction does deviate
    assert {(n, 1 if v > 0 else -1) for n, v in excused} == set(EXCEPTIONS)


@pytest.mark.parametrize("a,b", [(-100, -100), (-200, 0), (0, -200), (-200, -200), (24, -100), (-100, 24),
                                 (100, -200), (-200, 100)])
@pytest.mark.parametrize("pair", [(4, 5), (8, 10), (9, 11), (51, 52), (55, 57), (56, 58)])
def test_a_lip_pair_opens_by_the_sum_of_its_values(model, where, pair, a, b):
    """FAP 4 (lower the top lip) and 5 (raise the bottom lip) together open the inner lips by -(a + b) x MNS
    (and their outer/midpoint partners likewise): the standard's combination for the lips in contact.  A
    pressing value (a or b > 0) closes part of what the other opens."""
    up, lo = pair
    lu = spec.fap(up).fdp_point
    ll = spec.fap(lo).fdp_point
    mns = F.unit(model, up)
    du = F.point_motion(model, where, {up: a, lo: b}, lu)[1]
    dl = F.point_motion(model, where, {up: a, lo: b}, ll)[1]
    opening = du - dl
    want = -(a + b) * mns
    if a <= 24 and b <= 24:
        assert LO * want <= opening <= HI * want, (du, dl)
    else:       # beyond contact the pressing lip goes at half rate and pushes: never more than the sum closes
        assert LO * want <= opening <= want + 0.5 * max(a, b) * mns


@pytest.mark.parametrize("value", [100.0, 200.0])
@pytest.mark.parametrize("fap_id", _PRESS_UP + _PRESS_LO)
def test_pressed_lips_never_cross(model, where, fap_id, value):
    """The physically impossible half of the exception: a lip pressed alone into the other does not pass it."""
    up = fap_id in _PRESS_UP
    lab = spec.fap(fap_id).fdp_point
    other = {"2.2": "2.3", "2.3": "2.2", "2.6": "2.8", "2.8": "2.6", "2.7": "2.9", "2.9": "2.7",
             "8.1": "2.3", "8.2": "2.2", "8.5": "2.8", "8.7": "2.6", "8.6": "2.9", "8.8": "2.7"}[lab]
    inner_up = lab if (up and lab.startswith("2.")) else other if not up else {"8.1": "2.2", "8.5": "2.6",
                                                                              "8.6": "2.7"}[lab]
    inner_lo = other if up else lab if lab.startswith("2.") else {"8.2": "2.3", "8.7": "2.8", "8.8": "2.9"}[lab]
    neutral = F.deform(model, {})
    gap0 = neutral[where[inner_up][0]][where[inner_up][1]][1] - neutral[where[inner_lo][0]][where[inner_lo][1]][1]
    du = F.point_motion(model, where, {fap_id: value}, inner_up, neutral)[1]
    dl = F.point_motion(model, where, {fap_id: value}, inner_lo, neutral)[1]
    assert gap0 + du - dl > -0.02 * model.fapu["MNS0"]          # MOT006's tolerance: 2 % of MNS0


@pytest.mark.parametrize("value", [100.0, 200.0, -100.0, -200.0])
@pytest.mark.parametrize("inner,outer", [(6, 53), (7, 54), (12, 59), (13, 60)])
def test_inner_and_outer_corner_together_move_the_corner_by_the_value(model, where, inner, outer, value):
    f = spec.fap(inner)
    d = np.asarray(f.direction, np.float64)
    u = F.unit(model, inner)
    for lab in (f.fdp_point, spec.fap(outer).fdp_point):
        r = float(F.point_motion(model, where, {inner: value, outer: value}, lab) @ d) / (value * u)
        assert LO <= r <= HI, (lab, r)


@pytest.mark.parametrize("value", [100.0, 200.0])
def test_thrust_tongue_moves_the_tip_by_the_value_along_its_path(model, where, value):
    moved = F.point_motion(model, where, {45: value}, "6.1")
    assert np.linalg.norm(moved) / (value * F.unit(model, 45)) == pytest.approx(1.0, abs=0.2)
    assert moved[2] > 0.5 * value * F.unit(model, 45)          # forward, rising to the lip opening
