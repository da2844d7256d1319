"""``mpeg4fa info``: scene summary (text and --json), positioned errors with exit 2, .fap delegation."""

from __future__ import annotations

import json

import pytest

from mpeg4fa.cli import main
from mpeg4fa.scene import parse, save

SCENE = """#VRML V2.0 utf8
DEF FACE Face {
  fap FAP { open_jaw 512 }
  fdp FDP {
    featurePointsCoord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0, 1 1 0 ] }
    faceDefTables [
      FaceDefTables { fapID 3 faceDefMesh [ FaceDefMesh { faceSceneGraphNode DEF Skin IndexedFaceSet {
          coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0, 1 1 0 ] } coordIndex [ 0 1 2 -1 1 3 2 -1 ] }
        intervalBorders [ 0 100 ] coordIndex [ 0 1 ] displacements [ 0 1 0, 0 2 0 ] } ] }
      FaceDefTables { fapID 1 highLevelSelect 4 faceDefMesh FaceDefMesh { faceSceneGraphNode USE Skin
        intervalBorders [ 0 63 ] coordIndex [ 3 ] displacements [ 1 0 0 ] } }
      FaceDefTables { fapID 3 faceDefTransform FaceDefTransform { faceSceneGraphNode DEF Jaw Transform { }
        fieldId 3 translationDef 0 -1 0 } }
    ]
    faceSceneGraph [ Transform { children [ Shape { geometry USE Skin } USE Jaw ] } ]
  }
}
"""


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "face.wrl"
    p.write_text(SCENE)
    return p


def test_info_json(scene_file, capsys):
    assert main(["info", str(scene_file), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "vrml"
    assert [(m["def"], m["vertices"], m["faces"]) for m in d["meshes"]] == [("Skin", 4, 2)]
    assert d["defs"] == ["FACE", "Jaw", "Skin"]
    assert d["transforms"]["count"] == 2 and d["transforms"]["defs"] == ["Jaw"]
    face = d["faces"][0]
    assert face["feature_points"] == 4 and face["fap_fields"] == ["open_jaw"]
    # tables per FAP: FAP 1 viseme 4 (one mesh, 1 vertex), FAP 3 twice (a mesh of 2 vertices and a transform)
    assert face["tables"] == [
        {"fapID": 1, "highLevelSelect": 4, "tables": 1, "meshes": 1, "vertices": 1, "transforms": 0},
        {"fapID": 3, "highLevelSelect": None, "tables": 2, "meshes": 1, "vertices": 2, "transforms": 1}]


def test_info_text(scene_file, capsys):
    assert main(["info", str(scene_file)]) == 0
    out = capsys.readouterr().out
    assert "Skin: 4 vertices, 2 faces" in out
    assert "FDP feature points: 4" in out
    assert "FAP 3 open_jaw: 2 table(s)" in out and "FAP 1 viseme select 4: 1 table(s)" in out


def test_info_gz_and_bt(tmp_path, capsys):
    s = parse(SCENE)
    save(s, tmp_path / "f.wrl.gz")
    save(s, tmp_path / "f.bt")
    assert main(["info", str(tmp_path / "f.wrl.gz"), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["info", str(tmp_path / "f.bt"), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["format"] == "vrml" and b["format"] == "bt"
    for d in (a, b):  # positions differ (the BT text has no header line)
        for item in d["meshes"] + d["faces"]:
            item.pop("position")
    assert a["meshes"] == b["meshes"] and a["faces"] == b["faces"]


def test_info_bad_input_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.wrl"
    text = SCENE.replace("fapID 3 faceDefTransform", "fapID 69 faceDefTransform")
    p.write_text(text)
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err
    off = text.index("69 faceDefTransform")
    line, col = text.count("\n", 0, off) + 1, off - text.rfind("\n", 0, off)
    assert err.splitlines()[0] == f"{p}:{line}:{col}: error: fapID 69 is outside 1..68"
    assert "^" in err


def test_info_strict_bifs(tmp_path, capsys):
    p = tmp_path / "alias.wrl"
    p.write_text("#VRML V2.0 utf8\nFAP { raise_b_lip_lm 40 }\n")
    assert main(["info", str(p)]) == 0
    capsys.readouterr()
    assert main(["info", str(p), "--strict-bifs"]) == 2
    assert "unknown FAP field 'raise_b_lip_lm' (BIFS name: lower_b_lip_lm)" in capsys.readouterr().err


def test_info_missing_file_exit_2(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope.wrl")]) == 2
    assert "nope.wrl" in capsys.readouterr().err


def test_info_fap_file(tmp_path, capsys):
    import mpeg4fa.fap as fap

    p = tmp_path / "one.fap"
    p.write_text("2.1 demo 25 1\n" + "0 0 1" + " 0" * 65 + "\n0 512\n")
    assert main(["info", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d == fap.describe(fap.read_fap(p))
