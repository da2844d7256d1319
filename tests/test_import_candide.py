"""CANDIDE-3 import: the .wfm reader (both layouts), feature points, units → FaceDefTables (D3)."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.errors import ParseError
from mpeg4fa.importers.candide import FP_VERTEX, import_candide, unit_equivalent_fap
from mpeg4fa.importers.wfm import parse_wfm, read_wfm
from mpeg4fa.model import FaceModel


@pytest.fixture(scope="module")
def wfm(realdata):
    return read_wfm(realdata / "candide" / "candide3_stripped.wfm")


def test_reads_real_file(wfm):
    # realdata README: 113 vertices, 184 triangles, 14 animation units, 38 shape units, texture coordinates
    assert wfm.vertices.shape == (113, 3) and wfm.faces.shape == (184, 3)
    assert len(wfm.animation_units) == 14 and len(wfm.shape_units) == 38
    assert [u.name for u in wfm.animation_units][:4] == ["Nose wrinkler", "Jaw z-push", "Jaw x-push", "Jaw drop"]
    assert [len(u.indices) for u in wfm.animation_units] == [26, 20, 28, 12, 10, 18, 14, 8, 10, 4, 10, 12, 12, 6]
    assert wfm.texcoords.shape == (113, 2)
    assert np.all(wfm.texcoords[[4, 35, 36, 37, 38, 39, 41, 42, 43]] == 0)
    assert wfm.vertices[0].tolist() == [0.0, 1.061, -0.371]


def test_feature_points_and_fapu(wfm):
    scene, rep = import_candide(wfm)
    model = FaceModel.from_scene(scene)
    V = wfm.vertices
    assert np.allclose(model.feature_points[spec.fdp_index("2.1")], V[10])  # bottom of the chin
    assert np.allclose(model.feature_points[spec.fdp_index("9.3")], V[5])   # nose tip
    # left is +x (MPEG4-FBA.md §4.2): the left outer lip corner 8.3 at x > 0
    assert model.feature_points[spec.fdp_index("8.3"), 0] > 0
    # D1 from the CANDIDE vertices: IRISD0 = v21.y - v22.y, MW0 = v31.x - v64.x, MNS0 = v6.y - v87.y
    assert model.fapu["IRISD0"] == pytest.approx(V[21, 1] - V[22, 1])
    assert model.fapu["MW0"] == pytest.approx(V[31, 0] - V[64, 0])
    assert model.fapu["MNS0"] == pytest.approx(V[6, 1] - V[87, 1])
    assert np.isfinite(model.feature_points).all()
    assert set(FP_VERTEX) | {"3.5"} <= set(spec.FEATURE_POINT_LABELS)


def test_jaw_drop_unit_equals_fap3_table(wfm):
    """The jaw-drop unit at parameter a equals the FAP 3 table at P = a · c / MNS (issue 11)."""
    scene, rep = import_candide(wfm)
    model = FaceModel.from_scene(scene)
    unit = next(u for u in wfm.animation_units if u.name == "Jaw drop")
    a = 0.7
    expected = wfm.vertices.copy()
    expected[unit.indices] += a * unit.deltas
    mns = model.fapu["MNS0"] / 1024
    # c: the chin's (vertex 10) motion per unit along FAP 3's direction (down)
    c = -unit.deltas[list(unit.indices).index(10), 1]
    P = unit_equivalent_fap(rep, "Jaw drop", 3, a, mns)
    assert P == pytest.approx(a * c / mns)
    got = model.deform({3: P})[0]
    assert np.abs(got - expected).max() < 1e-5
    # the chin drops by P × MNS (D3 with the FAPU honoured)
    assert expected[10, 1] - wfm.vertices[10, 1] == pytest.approx(-P * mns)


def test_symmetric_unit_split_left_right(wfm):
    scene, rep = import_candide(wfm)
    model = FaceModel.from_scene(scene)
    unit = next(u for u in wfm.animation_units if u.name == "Lip stretcher")
    c = rep.factors[("Lip stretcher", 53)]
    assert rep.factors[("Lip stretcher", 54)] == pytest.approx(c)  # symmetric unit
    mw = model.fapu["MW0"] / 1024
    P = 0.5 * c / mw
    both = model.deform({53: P, 54: P})[0]
    expected = wfm.vertices.copy()
    expected[unit.indices] += 0.5 * unit.deltas
    assert np.abs(both - expected).max() < 1e-5
    left_only = model.deform({53: P})[0] - model.deform({})[0]
    assert np.all(left_only[wfm.vertices[:, 0] < -1e-9] == 0)  # the right side stays


def test_two_units_share_fap19_intervals(wfm):
    scene, rep = import_candide(wfm)
    assert rep.tables[19] == ["Eyes closed", "Upper lid raiser"]
    model = FaceModel.from_scene(scene)
    irisd = model.fapu["IRISD0"] / 1024
    p31 = spec.fdp_index("3.1")
    v = FP_VERTEX["3.1"]
    down = model.deform({19: 100})[0][v] - wfm.vertices[v]
    up = model.deform({19: -100})[0][v] - wfm.vertices[v]
    assert down[1] == pytest.approx(-100 * irisd) and up[1] == pytest.approx(100 * irisd)
    assert p31 == 14


def test_shape_units(wfm):
    base, _ = import_candide(wfm)
    wide, _ = import_candide(wfm, shape={"Mouth width": 0.5})
    mw = lambda sc: FaceModel.from_scene(sc).fapu["MW0"]
    assert mw(wide) != pytest.approx(mw(base))
    with pytest.raises(ParseError, match="unknown shape unit"):
        import_candide(wfm, shape={"No such unit": 1})


FULL = """# CANDIDE-3.1.6 (test file written for mpeg4fa in the full layout)
# Bj\xf6rn's history line, Latin-1
# VERTEX LIST:
4
  0.000000   0.000000   0.000000
  1.000000   0.000000   0.000000
  0.000000   1.000000   0.000000
  0.000000   0.000000   1.000000
# FACE LIST:
2
0 1 2
0 2 3
# ANIMATION UNITS LIST:
2
//nose left wrinkler

# FAP 3 open_jaw
# MNS
1
0 0 -1 0

# Eyes closed
2
1 0 -0.5 0
2 0 -0.5 0
# SHAPE UNITS LIST:
0
# ANIMATION PARAMETERS:
1
1 0.25
# SHAPE PARAMETERS:
0
# TEXTURE:
2
0 0.5 0.5
3 1 1
face.bmp
# GLOBAL MOTION:
0 0 0
1 1 1
0 0 0
# END OF FILE
"""


def test_full_layout_variant():
    w = parse_wfm(FULL, "full.wfm")
    assert w.vertices.shape == (4, 3) and w.faces.shape == (2, 3)
    assert w.animation_units[0].fap == (3, "MNS") and w.animation_units[1].name == "Eyes closed"
    assert w.animation_params.tolist() == [0.0, 0.25]
    assert w.texture_file == "face.bmp" and w.texcoords[3].tolist() == [1.0, 1.0]
    assert w.global_motion.shape == (3, 3)


@pytest.mark.parametrize("text,line,col,msg", [
    ("# VERTEX LIST:\n2\n0 0 0\n0 x 0\n# FACE LIST:\n0\n", 4, 3, "'x' is not a number"),
    ("# VERTEX LIST:\n1\n0 0\n", 3, 1, "3 numbers"),
    ("# VERTEX LIST:\n1\n0 0 0\n# FACE LIST:\n1\n0 0 5\n", 6, 1, "face vertex 5 is outside 0..0"),
    ("# VERTEX LIST:\n1\n0 0 nan\n# FACE LIST:\n0\n", 3, 5, "not a finite number"),
    ("# VERTEX LIST:\n2\n0 0 0\n", 4, 1, "unexpected end of file"),
    ("hello\n", 1, 1, "expected a '# SECTION:' line"),
])
def test_errors_are_positioned(text, line, col, msg):
    with pytest.raises(ParseError) as e:
        parse_wfm(text, "bad.wfm")
    assert (e.value.lineno, e.value.colno) == (line, col) and msg in e.value.msg


def test_cli_import_candide_validates(tmp_path, realdata, capsys):
    from mpeg4fa.cli import main
    from mpeg4fa.scene import load

    out = tmp_path / "candide.wrl"
    rc = main(["import", "candide", str(realdata / "candide" / "candide3_stripped.wfm"), "-o", str(out),
               "--json", "--shape", "Mouth width=0.2"])
    assert rc == 0 and out.is_file()
    import json

    report = json.loads(capsys.readouterr().out)
    assert not [f for f in report["findings"] if f["severity"] == "error"]
    assert report["tables"]["3"] == ["Jaw drop"]
    model = FaceModel.from_scene(load(out))
    assert len(model.feature_points) == 84 and model.has_table(3)
    # decodes the real VREng stream (FAPs without tables have no effect, D11)
    from mpeg4fa import decode
    from mpeg4fa.fap import read_fap

    anim = decode(model, read_fap(realdata / "vreng" / "jag.fap"))
    assert anim.n_frames == 169 and np.isfinite(anim.meshes[0].points).all()
    assert main(["import", "candide", str(realdata / "candide" / "candide3_stripped.wfm"), "-o",
                 str(tmp_path / "x.wrl"), "--shape", "oops"]) == 2
