"""`mpeg4fa validate`: one deliberately broken model per finding code, each yielding exactly that code at the
position of the offending field (positions computed here from the generated text, independently)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.cli import main
from mpeg4fa.scene import parse
from mpeg4fa.validate import CODES, exit_status, validate

# D1 worked-example positions (z = 0 so every point lies on the planar skin below)
D1 = {"3.1": (34.5, 108), "3.2": (-34.5, 108), "3.3": (34.5, 92), "3.4": (-34.5, 92), "3.5": (34.5, 100),
      "3.6": (-34.5, 100), "9.15": (0, 49), "2.2": (0, 19), "8.3": (25, 18), "8.4": (-25, 18)}


def feature_points(overrides: dict[str, tuple[float, float, float]] | None = None) -> np.ndarray:
    """84 symmetric points on the plane z = 0: the D1 ones; of every other left/right pair the lower
    fdp_index at +x and its mirror at -x with the same y; unpaired points at x = 0."""
    pts = np.zeros((84, 3))
    for p in spec.feature_points():
        if p.label in D1:
            pts[p.fdp_index, :2] = D1[p.label]
        elif p.mirror:
            first = min(p.fdp_index, spec.fdp_index(p.mirror))
            x = 8.0 + (first % 5)
            pts[p.fdp_index, :2] = (x if p.fdp_index == first else -x, 10.0 + 1.3 * first)
        else:
            pts[p.fdp_index, :2] = (0.0, 10.0 + 1.3 * p.fdp_index)
    for label, xyz in (overrides or {}).items():
        pts[spec.fdp_index(label)] = xyz
    return pts


def grid():
    xs = np.arange(-60, 61, 5.0)
    ys = np.arange(0, 131, 5.0)
    V = np.array([(x, y, 0.0) for y in ys for x in xs])
    nx = len(xs)
    faces = []
    for j in range(len(ys) - 1):
        for i in range(nx - 1):
            a = j * nx + i
            faces.append((a, a + 1, a + nx + 1, a + nx))
    return V, faces


def fmt(a) -> str:
    return " ".join(repr(float(x)) if not float(x).is_integer() else str(int(x)) for x in np.ravel(a))


def scene_text(*, fp=None, n_fp=84, tables: str | None = None, faces_extra: str = "", extra_graph: str = "",
               vertices_extra: int = 0) -> str:
    V, faces = grid()
    if vertices_extra:
        V = np.vstack([V, np.full((vertices_extra, 3), 500.0)])
    pts = feature_points() if fp is None else fp
    chin = int(np.argmin(np.linalg.norm(V[:, :2] - pts[spec.fdp_index("2.1"), :2], axis=1)))
    if tables is None:
        tables = (f"FaceDefTables {{ fapID 3 faceDefMesh [ FaceDefMesh {{ faceSceneGraphNode USE Skin\n"
                  f"  intervalBorders [ 0 1000 ] coordIndex [ {chin} ] displacements [ 0 -1 0 ] }} ] }}")
    ci = " ".join(" ".join(map(str, f)) + " -1" for f in faces) + faces_extra
    return f"""#VRML V2.0 utf8
DEF TheFace Face {{
  fdp FDP {{
    featurePointsCoord Coordinate {{ point [ {fmt(pts[:n_fp])} ] }}
    faceSceneGraph [
      Shape {{ geometry DEF Skin IndexedFaceSet {{
        coord Coordinate {{ point [ {fmt(V)} ] }}
        coordIndex [ {ci} ] }} }}
{extra_graph}
    ]
    faceDefTables [
{tables}
    ]
  }}
}}
"""


def pos_of(text: str, needle: str, occurrence: int = 0) -> tuple[int, int]:
    """1-based line/col of the first character of ``needle`` (its ``occurrence``-th appearance)."""
    i = -1
    for _ in range(occurrence + 1):
        i = text.index(needle, i + 1)
    line = text.count("\n", 0, i) + 1
    return line, i - text.rfind("\n", 0, i)


def run(text: str, select: str | None = None, **kw):
    return validate(parse(text, "face.wrl"), select=select, **kw)


def codes(findings):
    return [f.code for f in findings]


def test_base_model_has_no_errors():
    fs = run(scene_text(), motion=False)
    assert not [f for f in fs if f.severity == "error"], fs
    assert not [f for f in fs if f.code.startswith(("FDP", "TAB", "MSH"))], fs


def test_fdp001_missing_points_named():
    text = scene_text(n_fp=68)
    fs = run(text, "FDP001")
    assert codes(fs) == ["FDP001"]
    assert "68 of 84" in fs[0].message and "10.1" in fs[0].message and "11.6" not in fs[0].message[:40]
    line, col = pos_of(text, "[", 0)  # point [ of featurePointsCoord
    assert (fs[0].line, fs[0].col) == (line, col)


def test_fdp003_negative_es0():
    # D1 error example: +x to the face's right swaps 3.5 and 3.6
    pts = feature_points({"3.5": (-34.5, 100, 0), "3.6": (34.5, 100, 0)})
    fs = run(scene_text(fp=pts), "FDP003")
    assert codes(fs) == ["FDP003"]
    assert "ES0 = 3.5.x - 3.6.x = -69 is not positive" in fs[0].message


def test_fdp004_implausible_ratio():
    pts = feature_points({"8.3": (60, 18, 0), "8.4": (-60, 18, 0)})  # MW0/ES0 = 120/69
    fs = run(scene_text(fp=pts), "FDP004")
    assert codes(fs) == ["FDP004"] and "MW0/ES0" in fs[0].message


def test_fdp005_point_off_surface():
    pts = feature_points({"9.3": (0, 60, 30)})  # 30 units in front of the planar skin
    fs = run(scene_text(fp=pts), "FDP005", motion=False)
    assert codes(fs) == ["FDP005"] and "9.3" in fs[0].message


def test_fdp006_asymmetric_mirror():
    pts = feature_points({"4.1": (20, 70, 0)})
    fs = run(scene_text(fp=pts), "FDP006")
    assert codes(fs) == ["FDP006"] and "4.1" in fs[0].message and "4.2" in fs[0].message


def test_fdp007_right_iris_differs():
    pts = feature_points({"3.4": (-34.5, 95, 0)})
    fs = run(scene_text(fp=pts), "FDP007")
    assert codes(fs) == ["FDP007"]


TABLE = ("FaceDefTables {{ fapID {fap} highLevelSelect {sel} faceDefMesh [ FaceDefMesh {{ faceSceneGraphNode "
         "{target}\n  intervalBorders {borders} coordIndex {ci} displacements {disp} }} ] }}")


def table(fap=3, sel=1, target="USE Skin", borders="[ 0 1000 ]", ci="[ 10 ]", disp="[ 0 -1 0 ]"):
    return TABLE.format(fap=fap, sel=sel, target=target, borders=borders, ci=ci, disp=disp)


@pytest.mark.parametrize("borders,msg", [
    ("[ 0 50 50 ]", "strictly increasing (item 3: 50 after 50)"),
    ("[ 10 50 90 ]", "exactly one 0 (found none)"),
])
def test_tab004_borders(borders, msg):
    text = scene_text(tables=table(borders=borders, disp="[ 0 -1 0, 0 -1 0 ]"))
    fs = run(text, "TAB004")
    assert codes(fs) == ["TAB004"] and msg in fs[0].message
    assert (fs[0].line, fs[0].col) == pos_of(text, borders)


def test_tab005_count():
    # D2 example: borders [-100 0 50 200], coordIndex [10 11] need 6 vectors; 5 given
    disp = "[ " + ", ".join(["0 1 0"] * 5) + " ]"
    text = scene_text(tables=table(borders="[ -100 0 50 200 ]", ci="[ 10 11 ]", disp=disp))
    fs = run(text, "TAB005")
    assert codes(fs) == ["TAB005"]
    assert "displacements has 5 vectors; expected K×(N−1) = 2×3 = 6" in fs[0].message
    assert (fs[0].line, fs[0].col) == pos_of(text, disp)


@pytest.mark.parametrize("ci,msg", [("[ 10 10 ]", "item 2 repeats vertex 10"), ("[ 5000 ]", "item 1 = 5000 is outside 0..674")])
def test_tab006_coord_index(ci, msg):
    n = len(ci.split()) - 2
    text = scene_text(tables=table(ci=ci, disp="[ " + ", ".join(["0 1 0"] * n) + " ]"))
    fs = run(text, "TAB006")
    assert codes(fs) == ["TAB006"] and msg in fs[0].message
    assert (fs[0].line, fs[0].col) == pos_of(text, ci)


def test_tab007_target_not_in_graph():
    text = scene_text(tables=table(target="IndexedFaceSet { coord Coordinate { point [ 0 0 0 ] } }",
                                   ci="[ 0 ]"))
    fs = run(text, "TAB007")
    assert codes(fs) == ["TAB007"] and "not reachable" in fs[0].message


def test_tab007_transform_target_wrong_type():
    tables = ("FaceDefTables { fapID 49 faceDefTransform [ FaceDefTransform { faceSceneGraphNode USE Skin "
              "fieldId 1 rotationDef 0 1 0 1 } ] }")
    text = scene_text(tables=tables)
    fs = run(text, "TAB007")
    assert codes(fs) == ["TAB007"] and "expected a Transform" in fs[0].message
    assert (fs[0].line, fs[0].col) == pos_of(text, "USE Skin fieldId")


def test_tab008_field_id():
    tables = ("FaceDefTables { fapID 49 faceDefTransform [ FaceDefTransform { faceSceneGraphNode USE Head "
              "fieldId 4 } ] }")
    graph = "      DEF Head Transform { children [ ] }"
    text = scene_text(tables=tables, extra_graph=graph)
    fs = run(text, "TAB008")
    assert codes(fs) == ["TAB008"] and "fieldId 4" in fs[0].message
    assert (fs[0].line, fs[0].col) == pos_of(text, "4 } ] }")


def test_tab002_duplicate_keys_and_tab003_unselected():
    text = scene_text(tables=table() + "\n" + table() + "\n" + table(fap=1, sel=15))
    fs = run(text, "TAB002,TAB003")
    assert sorted(codes(fs)) == ["TAB002", "TAB003"]
    dup = next(f for f in fs if f.code == "TAB002")
    assert "FAP 3 (open_jaw) has 2 FaceDefTables" in dup.message
    assert (dup.line, dup.col) == pos_of(text, "FaceDefTables", 1)


def test_tab009_empty_mesh():
    text = scene_text(tables=table(ci="[ ]", disp="[ ]"))
    fs = run(text, "TAB009")
    assert codes(fs) == ["TAB009"]


def test_coverage():
    fs = run(scene_text(), "COV")
    infos = [f for f in fs if f.code == "COV001"]
    warns = [f for f in fs if f.code == "COV002"]
    # one table (FAP 3): 65 low-level FAPs, 14 visemes and 6 expressions have none
    assert len(infos) == 65 + 14 + 6
    # only group 2 is partly covered (the others are not covered at all)
    assert len(warns) == 1 and "group 2" in warns[0].message and "1 of 16" in warns[0].message


def test_msh_checks():
    text = scene_text(faces_extra=" 0 1 26 25 -1 0 0 1 -1", vertices_extra=1)
    fs = run(text, "MSH")
    assert sorted(codes(fs)) == ["MSH001", "MSH002", "MSH004"]
    text = scene_text(faces_extra=" 0 1 9999 -1")
    assert codes(run(text, "MSH")) == ["MSH005"]
    text = scene_text(faces_extra=" 1 26 500 -1")  # interior edge 1-26 now has three faces
    assert "MSH003" in codes(run(text, "MSH"))


def test_mot001_wrong_direction_and_mot002_scale():
    V, _ = grid()
    pts = feature_points()
    chin = int(np.argmin(np.linalg.norm(V[:, :2] - pts[spec.fdp_index("2.1"), :2], axis=1)))
    # FAP 3 open_jaw is "down": a table moving the chin UP is MOT001
    text = scene_text(tables=table(ci=f"[ {chin} ]", disp="[ 0 1 0 ]"))
    assert codes(run(text, "MOT001")) == ["MOT001"]
    # moving it down by 100 × P × MNS is MOT002 (D3: displacements are per FAP unit, scaled by the FAPU)
    text = scene_text(tables=table(ci=f"[ {chin} ]", disp="[ 0 -100 0 ]"))
    fs = run(text, "MOT")
    assert "MOT002" in codes(fs) and "MOT001" not in codes(fs)
    # exactly P × MNS: clean
    assert not [f for f in run(scene_text(tables=table(ci=f"[ {chin} ]", disp="[ 0 -1 0 ]")), "MOT001,MOT002")]


def test_mot007_table_misses_feature_point():
    fs = run(scene_text(tables=table(ci="[ 0 ]", disp="[ 0 -1 0 ]")), "MOT007")
    assert codes(fs) == ["MOT007"] and "2.1" in fs[0].message


def test_mot003_mirror():
    V, _ = grid()
    pts = feature_points()
    near = lambda lab: int(np.argmin(np.linalg.norm(V[:, :2] - pts[spec.fdp_index(lab), :2], axis=1)))
    l, r = near("2.4"), near("2.5")
    good = table(fap=6, ci=f"[ {l} ]", disp="[ 1 0 0 ]") + "\n" + table(fap=7, ci=f"[ {r} ]", disp="[ -1 0 0 ]")
    assert not codes(run(scene_text(tables=good), "MOT003"))
    bad = table(fap=6, ci=f"[ {l} ]", disp="[ 1 0 0 ]") + "\n" + table(fap=7, ci=f"[ {r} ]", disp="[ -1 1 0 ]")
    assert codes(run(scene_text(tables=bad), "MOT003")) == ["MOT003"]


def test_stream_checks(tmp_path):
    fap = tmp_path / "s.fap"
    mask = ["0"] * 68
    mask[2] = "1"   # FAP 3 (has a table)
    mask[18] = "1"  # FAP 19 (no table)
    fap.write_text("2.1 test 25 2\n" + " ".join(mask) + "\n0 100 50\n" + " ".join(mask) + "\n1 5000 0\n")
    fs = validate(parse(scene_text(), "face.wrl"), stream=str(fap), select="STR")
    assert "STR002" in codes(fs) and "STR003" in codes(fs) and "STR004" in codes(fs)
    s002 = next(f for f in fs if f.code == "STR002")
    assert "FAP 19" in s002.message and s002.line == 3


def test_syntax_error_is_syn001(tmp_path):
    p = tmp_path / "bad.wrl"
    p.write_text("#VRML V2.0 utf8\nFace { fdp FDP { featurePointsCoord Coordinate { point [ 1 2 ] } } }\n")
    fs = validate(str(p))
    assert codes(fs) == ["SYN001"] and fs[0].line == 2


def test_cli_json_and_exit_codes(tmp_path, capsys):
    p = tmp_path / "face.wrl"
    p.write_text(scene_text(n_fp=68))
    assert main(["validate", str(p), "--json", "--select", "FDP001"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [f["code"] for f in out] == ["FDP001"] and out[0]["severity"] == "warning"
    assert main(["validate", str(p), "--select", "FDP001", "--strict"]) == 1
    bad = tmp_path / "bad.wrl"
    bad.write_text(scene_text(tables=table(borders="[ 10 50 ]")))
    assert main(["validate", str(bad)]) == 2
    assert "TAB004" in capsys.readouterr().out
    assert main(["validate", "--list-codes"]) == 0
    listed = capsys.readouterr().out
    assert all(c in listed for c in CODES)


def test_exit_status():
    assert exit_status([]) == 0


def _near(label: str) -> int:
    V, _ = grid()
    pts = feature_points()
    return int(np.argmin(np.linalg.norm(V[:, :2] - pts[spec.fdp_index(label), :2], axis=1)))


def test_mot005_flips():
    # FAP 3 = 512 drops one vertex by 15 units (512 × 30/1024) past its 5-unit grid neighbours: triangles flip
    text = scene_text(tables=table(ci=f"[ {_near('2.1')} ]", disp="[ 0 -1 0 ]"))
    assert codes(run(text, "MOT005")) == ["MOT005"]
    # the same drop applied to the whole band of rows y <= 10 only stretches the row above: no flip
    V, _ = grid()
    band = np.nonzero(V[:, 1] <= 10)[0]
    text = scene_text(tables=table(ci="[ " + " ".join(map(str, band)) + " ]",
                                   disp="[ " + ", ".join(["0 -1 0"] * len(band)) + " ]"))
    assert codes(run(text, "MOT005")) == []


def test_mot006_lips_cross():
    # FAP 4 lower_t_midlip = 512 moves 2.2 down by 15 units, below 2.3 (5 units lower in this layout)
    text = scene_text(tables=table(fap=4, ci=f"[ {_near('2.2')} ]", disp="[ 0 -1 0 ]"))
    fs = run(text, "MOT006")
    assert codes(fs) == ["MOT006"] and "2.2" in fs[0].message
    text = scene_text(tables=table(fap=4, ci=f"[ {_near('2.2')} ]", disp="[ 0 -0.1 0 ]"))
    assert codes(run(text, "MOT006")) == []


def test_syn002_no_face():
    assert codes(validate(parse("#VRML V2.0 utf8\nGroup { }\n", "x.wrl"))) == ["SYN002"]


def test_tab001_fap_out_of_range_in_code():
    # the parser refuses fapID 69 (D10); a scene built in code reaches the validator's own check
    scene = parse(scene_text(), "face.wrl")
    fdp = scene.roots[0].get("fdp")
    fdp.fields["faceDefTables"][0].fields["fapID"] = 69
    fs = validate(scene, select="TAB001")
    assert codes(fs) == ["TAB001"] and "fapID 69 is outside 1..68" in fs[0].message


def test_str001_bad_stream(tmp_path):
    fap = tmp_path / "bad.fap"
    fap.write_text("2.1 test 25 1\n" + " ".join(["2"] * 68) + "\n0\n")
    fs = validate(parse(scene_text(), "face.wrl"), stream=str(fap), select="STR001")
    assert codes(fs) == ["STR001"] and fs[0].line == 2


def _sphere(centre, r, n=8):
    pts = []
    for i in range(1, n):
        th = np.pi * i / n
        for j in range(2 * n):
            ph = np.pi * j / n
            pts.append(np.asarray(centre) + r * np.array([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)]))
    faces = []
    for i in range(n - 2):
        for j in range(2 * n):
            a, b = i * 2 * n + j, i * 2 * n + (j + 1) % (2 * n)
            faces.append((a, b, b + 2 * n, a + 2 * n))
    return np.array(pts), faces


def test_mot004_eyelid_into_eyeball_and_not_closing():
    centre, r = (34.5, 100.0, -8.0), 8.0
    P, faces = _sphere(centre, r)
    ci = " ".join(" ".join(map(str, f)) + " -1" for f in faces)
    graph = (f"      DEF LeftEye Transform {{ children [ Shape {{ geometry IndexedFaceSet {{ coord Coordinate "
             f"{{ point [ {fmt(P)} ] }} coordIndex [ {ci} ] }} }} ] }}")
    eye = ("FaceDefTables { fapID 23 faceDefTransform [ FaceDefTransform { faceSceneGraphNode USE LeftEye "
           "fieldId 1 rotationDef 0 1 0 1 } ] }")
    lid = _near("3.1")
    # FAP 19 = 1024 moves the lid vertex by 16 × (0, -0.5, -0.5) = 8 down and 8 back: into the eyeball, and
    # it stays 14 units from 3.3 (more than 0.25 IRISD0 = 4): the lid neither closes nor stays outside
    text = scene_text(tables=eye + "\n" + table(fap=19, ci=f"[ {lid} ]", disp="[ 0 -0.5 -0.5 ]"), extra_graph=graph)
    fs = run(text, "MOT004")
    msgs = sorted(f.message for f in fs)
    assert codes(fs) == ["MOT004", "MOT004"]
    assert "does not close" in msgs[0] and "inside the eyeball" in msgs[1]
    # straight down by 20 units (1024 × 16/1024 × 1.25): 3.1's grid vertex (35, 110) lands on 3.3's (35, 90),
    # passing in front of the eyeball (its front is at z = 0, the skin plane)
    text = scene_text(tables=eye + "\n" + table(fap=19, ci=f"[ {lid} ]", disp="[ 0 -1.25 0 ]"), extra_graph=graph)
    assert codes(run(text, "MOT004")) == []


def test_fdp002_too_many_points():
    pts = np.vstack([feature_points(), [[0.0, 0.0, 0.0]]])
    text = scene_text(fp=pts, n_fp=85)
    fs = run(text, "FDP,SYN,TAB")
    assert codes(fs) == ["FDP002"] and "85 points; at most 84" in fs[0].message
    assert (fs[0].line, fs[0].col) == pos_of(text, "[", 0)


def test_str002_visemes_and_expressions(tmp_path):
    # D5: viseme_select1 = 3 at blend 40 is used; viseme_select2 = 5 at blend 63 has weight 0, so it is not
    fap = tmp_path / "v.fap"
    mask = ["0"] * 68
    mask[0] = mask[1] = "1"
    fap.write_text("2.1 test 25 1\n" + " ".join(mask) + "\n0 3 5 63 0 2 10 4 0 0 0\n")
    fs = validate(parse(scene_text(), "face.wrl"), stream=str(fap), select="STR002")
    msgs = sorted(f.message for f in fs)
    assert len(fs) == 2 and msgs[0].startswith("expression 2 (sadness)") and msgs[1].startswith("viseme 3 (TH)")
