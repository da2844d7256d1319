"""The conformance suite's own machinery: the independent reference against the DECISIONS worked examples
(numbers from the decision text), the generated files (up to date, valid), and the coverage the issue asks for."""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import pytest

from conformance import reference as ref
from conformance.build import Case, ErrCase, fp, one_face, shapes, stream, tri
from conformance.cases import all_cases
from conformance.emit import fap_bytes, locate, scene_text
from conformance.model import Mesh, MeshEntry, Shape, Table, Xf, XfEntry

ROOT = Path(__file__).resolve().parents[1]
CASES_DIR = ROOT / "conformance" / "cases"
MNS = 30 / 1024


# ------------------------------------------------------------------------------- reference vs DECISIONS

def test_units_and_pairs_match_spec_tables():
    with open(ROOT / "mpeg4fa" / "spec" / "data" / "faps.csv", newline="", encoding="utf-8") as fh:
        units = tuple(r["units"] for r in csv.DictReader(fh))
    assert ref.UNITS == units
    from mpeg4fa import spec
    assert ref.LR_PAIRS == spec.LR_PAIRS and ref.IO_PAIRS == spec.IO_PAIRS


def test_d1_worked_example():
    raw = ref.fapu_raw(fp())
    assert raw == {"IRISD0": 16, "ES0": 69, "ENS0": 51, "MNS0": 30, "MW0": 50}
    assert ref.unit_of(19, raw) == 0.015625 and ref.unit_of(27, raw) == 0.0673828125
    assert ref.unit_of(31, raw) == 0.0498046875 and ref.unit_of(3, raw) == 0.029296875
    assert ref.unit_of(6, raw) == 0.048828125 and ref.unit_of(49, raw) == 1e-5 and ref.unit_of(1, raw) == 1
    assert 512 * ref.unit_of(3, raw) == 15 and 1024 * ref.unit_of(19, raw) == 16
    with pytest.raises(ValueError, match="ES0"):
        ref.fapu_raw(fp(p3_5=(-34.5, 100, 18), p3_6=(34.5, 100, 18)))
    with pytest.raises(ValueError, match="9.15"):
        ref.fapu_raw(fp(60))
    ref.fapu_raw(fp(68))          # D12: 68 points are enough


# D3 worked table: (P, beyond, Σ ℓ_j·D_j)
D3_TABLE = [(120, "extrapolate", (0, -1.7, 0.35)), (120, "clamp", (0, -1.7, 0.35)), (-40, "clamp", (0, -0.4, 0)),
            (300, "extrapolate", (0, -3.5, 1.25)), (300, "clamp", (0, -2.5, 0.75)),
            (-150, "extrapolate", (0, -1.5, 0)), (-150, "clamp", (0, -1, 0)), (25, "clamp", (0, -0.5, 0)),
            (0, "extrapolate", (0, 0, 0))]


@pytest.mark.parametrize("p,beyond,want", D3_TABLE)
def test_d3_worked_table(p, beyond, want):
    d = [(0, 0.01, 0), (0, -0.02, 0), (0, -0.01, 0.005)]
    ell = ref.overlap_lengths(p, [-100, 0, 50, 200], beyond)
    got = [sum(ell[j] * d[j][c] for j in range(3)) for c in range(3)]
    assert got == pytest.approx(want, abs=1e-12)
    delta = [MNS * g for g in got]
    assert delta == pytest.approx([MNS * w for w in want], abs=1e-12)


def test_d3_one_sided_and_lengths():
    assert ref.overlap_lengths(-20, [0, 100], "extrapolate") == [-20]
    assert ref.overlap_lengths(-20, [0, 100], "clamp") == [0]
    assert ref.overlap_lengths(120, [-100, 0, 50, 200], "extrapolate") == [0, 50, 70]
    assert ref.overlap_lengths(-40, [-100, 0, 50, 200], "extrapolate") == [-40, 0, 0]
    assert ref.overlap_lengths(300, [-100, 0, 50, 200], "extrapolate") == [0, 50, 250]


def _head(rot=(0.0, 0.0, 1.0, 0.0)):
    nose = Mesh("Nose", [(0.0, 0.0, 10.0)], [])
    return Xf("Head", [Shape(nose)], center=(0, -10, 0), rotation=rot)


def _point(tables, xf, records, **options):
    return ref.decode_raw(one_face(tables, [xf]), stream(25, records), options)


def test_d4_worked_examples():
    h = _head()
    yaw = Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 1))])
    assert _point([yaw], h, [(0, {49: 10000})])[0][0] == pytest.approx([0.998334, 0, 9.950042], abs=1e-6)
    pitch = Table(48, xforms=[XfEntry(h, 1, rotation_def=(1, 0, 0, 1))])
    for order in ([yaw, pitch], [pitch, yaw]):          # fapID order, whatever the document order
        got = _point(order, h, [(0, {48: 10000, 49: 10000})])[0][0]
        assert got == pytest.approx([0.998334, -1.043305, 10.898667], abs=1e-6)
        assert got != pytest.approx([1.093014, -1.048293, 10.893680], abs=1e-4)   # the wrong order R_49·R_48
    model_units = Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 0.00001))])
    assert _point([model_units], h, [(0, {49: 10000})], transform_units="model")[0][0] == pytest.approx(
        [0.998334, 0, 9.950042], abs=1e-6)
    assert _point([yaw], h, [(0, {49: 10000})], table_units="model")[0][0] == pytest.approx(
        [0.998334, 0, 9.950042], abs=1e-6)
    jaw = Xf("Jaw", [Shape(Mesh("C", [(0.0, 0.0, 0.0)], []))], translation=(0, -4, 1))
    tr = Table(3, xforms=[XfEntry(jaw, 3, translation_def=(0, -0.1, 0.02))])
    assert _point([tr], jaw, [(0, {3: 512})])[0][0] == pytest.approx([0, -5.5, 1.3], abs=1e-12)
    pupil = Xf("P", [Shape(Mesh("D", [(1.0, 1.0, 1.0)], []))])
    sc = Table(29, xforms=[XfEntry(pupil, 2, scale_def=(1.1, 1.1, 1))])
    got = _point([sc], pupil, [(0, {29: 128}), (1, {29: -128})])
    assert got[0][0] == pytest.approx([1.2, 1.2, 1], abs=1e-12) and got[1][0] == pytest.approx([0.8, 0.8, 1])


def test_d4_vrml_matrix_order():
    # T·C·R·SR·S·SR⁻¹·C⁻¹ on a point, by hand: scale 2 along an axis rotated 90° about z = scale 2 along y.
    m = ref.transform_matrix((0, 0, 0), (0, 0, 0), ref.rot_matrix((0, 0, 1, 0)), (0, 0, 1, math.pi / 2), (2, 1, 1))
    assert ref.apply(m, (1, 1, 0)) == pytest.approx((1, 2, 0), abs=1e-12)
    m = ref.transform_matrix((1, 0, 0), (0, 5, 0), ref.rot_matrix((0, 0, 1, math.pi)), (0, 0, 1, 0), (1, 1, 1))
    assert ref.apply(m, (0, 6, 0)) == pytest.approx((1, 4, 0), abs=1e-12)


def test_d5_worked_examples():
    m = Mesh("M", [(0.0, 0.0, 0.0)] * 8, [])
    tables = [Table(1, 1, meshes=[MeshEntry(m, [0, 63], [7], [(0, 0.01, 0)])]),
              Table(1, 10, meshes=[MeshEntry(m, [0, 63], [7], [(0, -0.02, 0)])])]
    sc = one_face(tables, shapes(m))
    got = ref.decode_raw(sc, stream(25, [(0, {}, (1, 10, 40, 0))]))
    assert got[0][7] == pytest.approx([0, -0.06, 0], abs=1e-12)
    got = ref.decode_raw(sc, stream(25, [(0, {}, (1, 10, 40, 0))]), {"highlevel_amplitude": "unit"})
    assert got[0][7] == pytest.approx([0, (40 * 0.01 - 23 * 0.02) / 63, 0], abs=1e-12)
    e = Mesh("E", [(0.0, 0.0, 0.0)] * 4, [])
    tables = [Table(2, 1, meshes=[MeshEntry(e, [0, 63], [3], [(0.002, 0.001, 0)])]),
              Table(2, 6, meshes=[MeshEntry(e, [0, 63], [3], [(0, 0.004, 0)])])]
    got = ref.decode_raw(one_face(tables, shapes(e)), stream(25, [(0, {}, None, (1, 63, 6, 20, 0, 0))]))
    assert got[0][3] == pytest.approx([0.126, 0.143, 0], abs=1e-12)


def _fill(records, **options):
    opts = dict(ref.DEFAULT_OPTIONS, **options)
    frames = ref.frames_from_stream(stream(25, records), opts)
    return ref.fill_values(frames, opts)[0]


def test_d6_worked_table():
    recs = [(0, {3: 100}), (1, {}), (2, {19: 300}), (4, {3: 400})]
    want = {"hold": ([100, 100, 100, 400], [0, 0, 300, 300]), "zero": ([100, 0, 0, 400], [0, 0, 300, 0]),
            "interpolate": ([100, 175, 250, 400], [300, 300, 300, 300])}
    for policy, (w3, w19) in want.items():
        vals = _fill(recs, unmasked=policy)
        assert [v[3] for v in vals] == w3 and [v[19] for v in vals] == w19, policy


def test_d7_worked_example():
    recs = [(i, {6: 120, 4: -50}) for i in range(2)]
    faps = (7, 51, 53, 54)
    want = {False: (0, 0, 0, 0), True: (120, -50, 120, 120), "lr": (120, 0, 0, 0), "io": (0, -50, 120, 0)}
    for mirror, w in want.items():
        vals = _fill(recs, mirror=mirror)
        assert tuple(vals[1][f] for f in faps) == w, mirror


def test_d9_worked_example():
    jaw = Mesh("Jaw", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
    sc = one_face([Table(3, meshes=[MeshEntry(jaw, [0, 1000], [0], [(0, -0.001, 0)])])],
                  [Xf(None, [Shape(jaw)], translation=(0, 1, 0))])
    res = ref.decode(sc, stream(25, [(0, {3: 512})]), dtype=float)
    assert res["points_000"][0].ravel().tolist() == pytest.approx([0, 0.985, 0, 1, 1, 0, 0, 2, 0], abs=1e-12)
    assert res["faces_000"].tolist() == [[0, 1, 2]]


def test_d14_v20_divisor_and_d17_fap_node():
    m = tri("T")
    sc = one_face([Table(3, meshes=[MeshEntry(m, [0, 1000], [0], [(0, -1, 0)])])], shapes(m))
    got = ref.decode_raw(sc, stream(25, [(0, {3: 200})], version="2.0"), {"v20_divisor": 20})
    assert got[0][0][1] == pytest.approx(-10 * MNS)
    got = ref.decode_raw(sc, stream(25, [(0, {3: 200})], version="2.1"), {"v20_divisor": 20})
    assert got[0][0][1] == pytest.approx(-200 * MNS)


def test_fan_triangulation():
    assert ref.fan([[0, 1, 2, 3, 4], [5, 6, 7]]) == [(0, 1, 2), (0, 2, 3), (0, 3, 4), (5, 6, 7)]


def test_hand_values_of_every_case():
    n = 0
    for c in all_cases():
        if isinstance(c, Case) and c.hand:
            res = ref.decode(c.scene, c.stream, c.options, dtype=float)
            for inst, frame, vertex, want in c.hand:
                assert res[f"points_{inst:03d}"][frame, vertex].tolist() == pytest.approx(want, abs=1e-6), c.name
                n += 1
    assert n > 100


# ------------------------------------------------------------------------------- generated files

def test_generated_files_are_up_to_date(tmp_path):
    from conformance import regen
    assert regen.main([str(tmp_path)]) == 0
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    have = sorted(p.relative_to(CASES_DIR) for p in CASES_DIR.rglob("*") if p.is_file())
    assert made and made == have, "run `make conformance-regen`"
    for rel in made:
        assert (tmp_path / rel).read_bytes() == (CASES_DIR / rel).read_bytes(), f"{rel}: run make conformance-regen"


def test_case_folders_complete():
    dirs = sorted(p for p in CASES_DIR.iterdir() if p.is_dir())
    assert len(dirs) >= 100
    for d in dirs:
        meta = tomllib.loads((d / "case.toml").read_text(encoding="utf-8"))
        assert (d / meta["scene"]).is_file()
        if "stream" in meta:
            assert (d / meta["stream"]).is_file()
        if meta["kind"] == "positive":
            assert (d / "expected.npz").is_file()
        else:
            err = tomllib.loads((d / "expected_error.toml").read_text(encoding="utf-8"))
            assert err["error"] and err["file"] in (meta["scene"], meta.get("stream"))


def test_emitted_scenes_and_streams_parse():
    """The emitters write valid VRML97/BT and .fap (D9, D14): mpeg4fa's readers accept every positive case and
    read back the stream's numbers."""
    import numpy as np
    from mpeg4fa.fap import read_fap
    from mpeg4fa.scene import parse

    for c in all_cases():
        if not isinstance(c, Case):
            continue
        parse(scene_text(c.scene), c.name, strict_bifs=c.options.get("strict_bifs", False))
        if c.stream is None:
            continue
        fs = read_fap(__import__("io").BytesIO(fap_bytes(c.stream)),
                      range_check=c.options.get("range_check", "default"))
        assert fs.frame_numbers.tolist() == [r.frame for r in c.stream.records], c.name
        for i, r in enumerate(c.stream.records):
            for f, v in r.low.items():
                assert fs.mask[i, f - 1] and fs.values[i, f - 1] == np.float32(v), (c.name, i, f)
            if r.vis is not None:
                assert fs.viseme[i].tolist() == list(r.vis), c.name


def test_locate():
    assert locate("ab\ncd ef\n", "ef") == (2, 4)
    assert locate("x x x", "x", nth=2) == (1, 5)


# ------------------------------------------------------------------------------- coverage

def _tags():
    pos, neg = set(), set()
    for c in all_cases():
        (pos if isinstance(c, Case) else neg).update([c.clause, *c.covers])
    return pos, neg


def test_coverage_by_clause_option_field_group():
    pos, neg = _tags()
    for d in [f"D{i}" for i in range(1, 18) if i != 15]:       # D15: no bitstream decoder yet
        assert d in pos, d
    for d in ("D1", "D2", "D4", "D8", "D9", "D10", "D12", "D14", "D17"):
        assert d in neg, d
    options = ["fapu", "displacement_order", "beyond", "table_units", "transform_units", "highlevel_amplitude",
               "unmasked", "mirror", "fit", "scene_format", "face", "range_check", "v20_divisor", "strict_bifs"]
    for o in options:
        assert f"opt:{o}" in pos | neg, o
    for g in range(1, 11):
        assert f"group:{g}" in pos, g
    fields = ["Face.fap", "Face.fdp", "Face.fit", "Face.ttsSource", "Face.renderedFace", "FDP.featurePointsCoord",
              "FDP.textureCoord", "FDP.faceDefTables", "FDP.faceSceneGraph", "FDP.useOrthoTexture",
              "FaceDefTables.highLevelSelect", "FaceDefTables.faceDefMesh", "FaceDefTables.faceDefTransform",
              "FaceDefMesh.faceSceneGraphNode", "FaceDefMesh.intervalBorders", "FaceDefMesh.coordIndex",
              "FaceDefMesh.displacements", "FaceDefTransform.fieldId", "FaceDefTransform.rotationDef",
              "FaceDefTransform.scaleDef", "FaceDefTransform.translationDef", "FAP.viseme", "FAP.expression",
              "FAP.low_level"]
    for f in fields:
        assert f"field:{f}" in pos, f
    for feat in ("fap1", "fap2", "xf:center", "xf:scaleOrientation", "xf:nested", "use:shared_mesh", "long",
                 "use:def_in_table", "use:def_in_graph", "use:shared_transform", "scene:gzip", "field:FAP.all"):
        assert feat in pos, feat
    dialects = ["comments_blank_lines", "crlf", "cr", "bom", "latin1_name", "tabs", "mask69", "decimal_frames",
                "exponent_values", "name_spaces", "name_windows_path", "count_placeholder", "version_2_0",
                "version_2_2", "version_unknown", "greta_fap1", "decimal_values", "frame_gaps", "lenient",
                "fps_decimal"]
    for d in dialects:
        assert f"fap:{d}" in pos, d


def test_negative_cases_are_distinct_from_positive_names():
    names = [c.name for c in all_cases()]
    assert len(names) == len(set(names))
    assert all(("_err_" in c.name) == isinstance(c, ErrCase) for c in all_cases())
