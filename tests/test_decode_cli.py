"""``mpeg4fa decode`` and the NPZ layout contract (docs/decoder.md): D9 example end to end, D11 warning on
stderr, D17 single frame, options as flags, streamed multi-mesh NPZ, atomic failure."""

from __future__ import annotations

import zipfile

import numpy as np

from mpeg4fa import decode
from mpeg4fa.animate import decode_iter
from mpeg4fa.cli import main
from mpeg4fa.export.npz import read, write
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import D1_POINTS, feature_points_array, synthetic_face

FP = feature_points_array(D1_POINTS)
PTS = ", ".join(" ".join(f"{v:g}" for v in p) for p in FP)
SCENE = """#VRML V2.0 utf8
Face {
  fdp FDP {
    featurePointsCoord Coordinate { point [ %s ] }
    faceDefTables [
      FaceDefTables { fapID 3 faceDefMesh [
        FaceDefMesh {
          faceSceneGraphNode DEF Jaw IndexedFaceSet {
            coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 -1 ] }
          intervalBorders [ 0 1000 ] coordIndex [ 0 ] displacements [ 0 -0.001 0 ] } ] } ]
    faceSceneGraph [ Transform { translation 0 1 0 children [ Shape { geometry USE Jaw } ] }
                     Transform { translation 5 0 0 children [ Shape { geometry USE Jaw } ] } ]
  }
  %s
}
""" % (PTS, "%s")


def _fap(frames):
    """A .fap text: frames = list of (frame_number, {fap: value}) with FAPs 3..68 only."""
    lines = ["2.1 test 25 %d" % len(frames)]
    for n, vals in frames:
        mask = ["0"] * 68
        toks = [str(n)]
        for f in sorted(vals):
            mask[f - 1] = "1"
            toks.append(str(vals[f]))
        lines += [" ".join(mask), " ".join(toks)]
    return "\n".join(lines) + "\n"


def test_cli_d9_end_to_end(tmp_path, capsys):
    scene = tmp_path / "face.wrl"
    scene.write_text(SCENE % "", encoding="utf-8")
    stream = tmp_path / "talk.fap"
    stream.write_text(_fap([(0, {3: 512}), (2, {3: 256, 19: 100})]), encoding="utf-8")
    out = tmp_path / "out.npz"
    assert main(["decode", str(stream), "--model", str(scene), "-o", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    # the column of FAP 19's value token on the value line "2 256 100" (D11)
    assert ("talk.fap:5:7: warning: FAP 19 (close_t_l_eyelid) has no FaceDefTables in face.wrl; it has no effect "
            "(first used in frame 2)") in err
    d = read(out)
    assert set(d) >= {"frame", "time", "mesh_names", "points_000", "faces_000", "points_001", "faces_001"}
    assert d["frame"].dtype == np.int64 and list(d["frame"]) == [0, 2]
    np.testing.assert_allclose(d["time"], [0, 0.08])
    assert list(d["mesh_names"]) == ["Jaw", "Jaw"]
    assert d["points_000"].dtype == np.float32 and d["points_000"].shape == (2, 3, 3)
    np.testing.assert_allclose(d["points_000"][0], [(0, 0.985, 0), (1, 1, 0), (0, 2, 0)], atol=1e-6)
    np.testing.assert_allclose(d["points_001"][0, 0], (5, -0.015, 0), atol=1e-6)
    np.testing.assert_allclose(d["points_000"][1, 0], (0, 1 - 0.0075, 0), atol=1e-6)
    assert d["faces_000"].dtype == np.int32 and d["faces_000"].tolist() == [[0, 1, 2]]
    with zipfile.ZipFile(out) as z:
        assert all(i.filename.endswith(".npy") for i in z.infolist())
    # options as flags: clamp + table units (D3), explicit FAPU (D1)
    out2 = tmp_path / "out2.npz"
    assert main(["decode", str(stream), "--model", str(scene), "-o", str(out2), "--no-progress", "-q",
                 "--table-units", "model", "--fapu", "ES0=69,IRISD0=16,ENS0=51,MNS0=30,MW0=50",
                 "--beyond", "clamp", "--unmasked", "zero", "--mirror", "on", "--chunk", "1"]) == 0
    d2 = read(out2)
    np.testing.assert_allclose(d2["points_000"][0, 0], (0, 1 - 0.512, 0), atol=1e-6)


def test_cli_scene_fap_node_single_frame(tmp_path):
    scene = tmp_path / "face.wrl"
    scene.write_text(SCENE % "fap FAP { open_jaw 512 }", encoding="utf-8")
    out = tmp_path / "one.npz"
    assert main(["decode", "--model", str(scene), "-o", str(out), "--no-progress"]) == 0
    d = read(out)
    assert list(d["frame"]) == [0] and list(d["time"]) == [0.0]
    np.testing.assert_allclose(d["points_000"][0, 0], (0, 0.985, 0), atol=1e-6)


def test_cli_errors_leave_no_file(tmp_path, capsys):
    scene = tmp_path / "face.wrl"
    scene.write_text(SCENE % "", encoding="utf-8")
    stream = tmp_path / "bad.fap"
    stream.write_text(_fap([(0, {3: 8000})]), encoding="utf-8")     # beyond L = 7440 (D10)
    out = tmp_path / "x.npz"
    assert main(["decode", str(stream), "--model", str(scene), "-o", str(out), "--no-progress"]) == 2
    assert "error:" in capsys.readouterr().err and not out.exists()
    assert list(tmp_path.iterdir()) == [scene, stream] or sorted(p.name for p in tmp_path.iterdir()) == [
        "bad.fap", "face.wrl"]
    assert main(["decode", "--model", str(scene), "-o", str(out), "--no-progress"]) == 2   # no stream, no FAP node
    assert "D17" in capsys.readouterr().err
    assert main(["decode", str(stream), "--model", str(scene), "-o", str(out), "--fapu", "ES0=1"]) == 2


def test_npz_streams_chunks_for_several_meshes(tmp_path):
    from mpeg4fa.testing.faces import transform

    sc = synthetic_face(300, faps=(3, 4), region=0.3, seed=1)
    fdp = sc.roots[0].fields["fdp"]
    skin = fdp.fields["faceSceneGraph"][0]
    fdp.fields["faceSceneGraph"] = [skin, transform([skin], translation=(0, 0, 5)), transform([skin], scale=(2, 1, 1))]
    model = FaceModel.from_scene(sc)
    assert len(model.meshes) == 3
    st = FapStream.empty(23)
    st.set_fap(3, np.arange(23) * 10.0)
    st.set_fap(4, -np.arange(23) * 5.0)
    whole = decode(model, st)
    p1, p2 = tmp_path / "a.npz", tmp_path / "b.npz"
    write(whole, p1)
    write(decode_iter(model, st, chunk=5), p2)
    a, b = read(p1), read(p2)
    assert sorted(a) == sorted(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    for k in range(3):
        np.testing.assert_array_equal(a[f"points_{k:03d}"], whole.meshes[k].points)
    assert a["feature_points"].shape == (84, 3) and float(a["fps"]) == 25.0


def test_cli_v20_divisor(tmp_path):
    scene = tmp_path / "face.wrl"
    scene.write_text(SCENE % "", encoding="utf-8")
    stream = tmp_path / "old.fap"
    stream.write_text(_fap([(0, {3: 200})]).replace("2.1 test", "2.0 test", 1), encoding="utf-8")
    for div, p in (("1", 200), ("20", 10)):
        out = tmp_path / f"v{div}.npz"
        assert main(["decode", str(stream), "--model", str(scene), "-o", str(out), "--no-progress", "-q",
                     "--v20-divisor", div]) == 0
        np.testing.assert_allclose(read(out)["points_000"][0, 0], (0, 1 - p * 30 / 1024 * 0.001, 0), atol=1e-7)


def test_cli_d11_viseme_warning_position(tmp_path, capsys):
    """DECISIONS.md D11's worked example through the CLI: talk.fap:63:4 (the viseme_select1 token)."""
    from mpeg4fa.testing.faces import face_def_mesh, face_def_tables, face_scene, indexed_face_set, shape
    from mpeg4fa.scene import save

    ifs = indexed_face_set(np.zeros((16, 3)), [0, 1, 2, -1], def_name="Lips")
    tabs = [face_def_tables(1, v, meshes=[face_def_mesh(ifs, [0, 63], [v], [(0, 0.01, 0)])]) for v in range(1, 14)]
    scene = tmp_path / "face.wrl"
    save(face_scene(FP, tabs, [shape(ifs)]), scene)
    lines = ["2.1 talk 25 31"]
    for k in range(31):
        lines += (["1 " + " ".join(["0"] * 67), "30 14 1 50 0"] if k == 30 else [" ".join(["0"] * 68), str(k)])
    stream = tmp_path / "talk.fap"
    stream.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = tmp_path / "talk.npz"
    assert main(["decode", str(stream), "--model", str(scene), "-o", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert (f"{stream}:63:4: warning: viseme 14 (ou) has no FaceDefTables in face.wrl; it has no effect (first used "
            "in frame 30)") in err
    np.testing.assert_allclose(read(out)["points_000"][30, 1], (0, 0.13, 0), atol=1e-6)   # (1, 1) at P = 13
