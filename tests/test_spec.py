"""The standard's tables: facts stated independently of the CSVs (MPEG4-FBA.md §1–§4)."""

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.errors import ValidationError


def test_counts():
    assert len(spec.faps()) == 68
    assert len(spec.feature_points()) == 84
    assert len(spec.visemes()) == 15
    assert len(spec.expressions()) == 7
    assert len(spec.fap_groups()) == 10


def test_group_sizes_of_faps():
    # §2: groups 1..10 hold 2, 16, 12, 8, 4, 5, 3, 10, 4, 4 FAPs
    sizes = [sum(1 for f in spec.faps() if f.group == g) for g in range(1, 11)]
    assert sizes == [2, 16, 12, 8, 4, 5, 3, 10, 4, 4]


def test_feature_point_group_sizes():
    # §4.1: 2:14, 3:14, 4:6, 5:4, 6:4, 7:1, 8:10, 9:15, 10:10, 11:6
    sizes = {}
    for p in spec.feature_points():
        sizes[p.group] = sizes.get(p.group, 0) + 1
    assert sizes == {2: 14, 3: 14, 4: 6, 5: 4, 6: 4, 7: 1, 8: 10, 9: 15, 10: 10, 11: 6}
    # group start positions (§4.1)
    starts = {"2.1": 0, "3.1": 14, "4.1": 28, "5.1": 34, "6.1": 38, "7.1": 42, "8.1": 43, "9.1": 53,
              "10.1": 68, "11.1": 78}
    for label, idx in starts.items():
        assert spec.fdp_index(label) == idx
    assert spec.feature_point(83).label == "11.6"
    assert spec.fdp_index("9.15") == 67  # D12


def test_unidirectional_faps():
    # MPEG4-FBA.md §2.1: exactly FAPs 3, 14, 41, 42 and 47 are unidirectional
    assert [f.id for f in spec.faps() if f.unidirectional] == [3, 14, 41, 42, 47]
    assert list(np.nonzero(spec.FAP_UNIDIRECTIONAL)[0]) == [3, 14, 41, 42, 47]


def test_sample_rows():
    f = spec.fap(3)
    assert (f.name, f.units, f.positive_motion, f.fdp_point, f.quant_step) == ("open_jaw", "MNS", "down", "2.1", 4)
    assert spec.fap("head_pitch").quant_step == 170
    assert spec.fap(19).units == "IRISD"  # note 3: not MNS as Xface has it
    assert spec.fap(48).units == "AU"
    assert spec.fap(6).bifs_name == "stretch_l_corner" and spec.fap(53).bifs_name == "stretch_l_cornerlip"
    assert spec.fap(10).bifs_name == "lower_b_lip_lm"
    assert spec.fap(6).direction == (1.0, 0.0, 0.0)  # left = +x (§4.2)
    assert spec.fap(49).direction is None


def test_ranges_d10():
    # D10 worked examples
    assert spec.fap(3).documented_range == (0.0, 4320.0) and spec.fap(3).bitstream_limit == 7440
    assert spec.fap(48).documented_range == (-316200.0, 316200.0) and spec.fap(48).bitstream_limit == 316200
    assert spec.fap(19).documented_range == (-1080.0, 1080.0) and spec.fap(19).bitstream_limit == 1860
    assert spec.fap(63).documented_range == (-680.0, 680.0)


def test_mirrors_are_symmetric():
    for p in spec.feature_points():
        if p.mirror:
            assert spec.feature_point(p.mirror).mirror == p.label


def test_visemes_and_expressions():
    assert spec.viseme(1).label == "PP" and spec.viseme(1).phonemes == ("p", "b", "m")
    assert spec.viseme(14).label == "ou"
    assert [e.name for e in spec.expressions()] == ["neutral", "joy", "sadness", "anger", "fear", "disgust",
                                                    "surprise"]


def test_fapu_units_d1():
    raw = {"IRISD0": 16, "ES0": 69, "ENS0": 51, "MNS0": 30, "MW0": 50}
    u = spec.fap_unit_values(raw)
    assert u[3] == 0.029296875 and u[19] == 0.015625 and u[6] == 0.048828125
    assert u[48] == 1e-5 and u[1] == 1.0 and u[2] == 1.0


def test_pairs_d7():
    assert len(spec.LR_PAIRS) == 23 and len(spec.IO_PAIRS) == 10
    for a, b in spec.IO_PAIRS:
        assert spec.fap(b).name.startswith(spec.fap(a).name.replace("cornerlip", "cornerlip")[:8])
        assert spec.fap(a).units == spec.fap(b).units


@pytest.mark.parametrize("bad", [0, 69, -1, "nope", True])
def test_bad_keys(bad):
    with pytest.raises(ValidationError):
        spec.fap(bad)
