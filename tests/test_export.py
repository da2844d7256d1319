"""Export registry, shared helpers, OBJ/PLY sequences, the `formats` command, atomic failure (issue 6)."""

from __future__ import annotations

import json
import struct
import wave
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mpeg4fa.cli import main
from mpeg4fa.errors import ExportError, UnsupportedError, ValidationError
from mpeg4fa.export import FORMATS, ExportFormat, format_for, register_exporter, write
from mpeg4fa.export import _common as C
from mpeg4fa.testing.animations import overlap, synthetic_animation


@pytest.fixture(scope="module")
def anim():
    return synthetic_animation(n_frames=6)


# ------------------------------------------------------------------------------------------- registry

def test_registry_picks_by_name_and_suffix():
    assert format_for("x.glb").name == "glb"
    assert format_for("x.GLTF").name == "gltf"
    assert format_for("x.usda").name == "usda"
    assert format_for("x.usd").name == "usdc"
    assert format_for("out", "OBJ").name == "obj"
    assert FORMATS["obj"].sequence and FORMATS["ply"].sequence and not FORMATS["glb"].sequence
    with pytest.raises(UnsupportedError, match="--format"):
        format_for("out/")
    with pytest.raises(UnsupportedError, match="unknown export format 'fbx'"):
        format_for("x.glb", "fbx")


def test_every_registered_writer_module_has_write():
    for fmt in FORMATS.values():
        if fmt.name == "npz":
            continue                                        # written by the decoder issue
        assert callable(fmt.writer()), fmt.name


def test_register_exporter_adds_a_format(tmp_path):
    register_exporter(ExportFormat("objx", "mpeg4fa.export.obj", (".objseq",), "test alias", True))
    try:
        assert format_for(tmp_path / "a.objseq").name == "objx"
    finally:
        del FORMATS["objx"]


def test_formats_command_json(capsys):
    assert main(["formats", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(FORMATS)
    glb = next(r for r in rows if r["name"] == "glb")
    assert glb["suffixes"] == [".glb"] and "morph" in glb["description"]


def test_formats_command_text(capsys):
    assert main(["formats"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in ("obj", "ply", "glb", "gltf", "usdc", "usda")) and "(folder)" in out


# ------------------------------------------------------------------------------------------- helpers

def test_d3_overlap_worked_example():
    """D3 worked example: borders [-100 0 50 200], P = 120 → 50·b + 70·c; P = −40 → −40·a; extrapolate."""
    a, b, c = (-np.inf, 0.0), (0.0, 50.0), (50.0, np.inf)
    p = np.array([120.0, -40.0, 300.0, -150.0, 25.0, 0.0])
    np.testing.assert_array_equal(overlap(p, *a), [0, -40, 0, -150, 0, 0])
    np.testing.assert_array_equal(overlap(p, *b), [50, 0, 50, 0, 25, 0])
    np.testing.assert_array_equal(overlap(p, *c), [70, 0, 250, 0, 0, 0])


def test_local_matrix_matches_d4_example_1():
    """D4 example 1: center (0, −10, 0), R(y, 0.1): point (0, 0, 10) → (0.998334, 0, 9.950042)."""
    from types import SimpleNamespace

    q = np.array([[0, np.sin(0.05), 0, np.cos(0.05)]])
    tr = SimpleNamespace(translation=np.zeros((1, 3)), center=np.array([0, -10.0, 0]), rotation=q,
                         scale_orientation=np.array([0, 0, 1, 0.0]), scale=np.ones((1, 3)))
    m = C.local_matrices(tr)[0]
    np.testing.assert_allclose(m[:3, :3] @ [0, 0, 10] + m[:3, 3], [0.998334, 0, 9.950042], atol=1e-6)


finite = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(finite, min_size=16, max_size=16), st.lists(st.floats(0.2, 3.0), min_size=3, max_size=3))
def test_local_matrix_is_the_vrml_product(v, s):
    """T·C·R·SR·S·SR⁻¹·C⁻¹ (D4) from the quaternion code equals the explicit 4×4 product (scipy rotations)."""
    from types import SimpleNamespace

    from scipy.spatial.transform import Rotation

    from mpeg4fa.testing.animations import _matrix

    q = np.array(v[6:10]) + [0, 0, 0, 6.0]                     # never zero
    q /= np.linalg.norm(q)
    so = np.array(v[10:14])
    tr = SimpleNamespace(translation=np.array([v[0:3]]), center=np.array(v[3:6]), rotation=q[None],
                         scale_orientation=so, scale=np.array([s]))
    want = _matrix(v[0:3], v[3:6], q, so, s)
    np.testing.assert_allclose(C.local_matrices(tr)[0], want, atol=1e-9)
    np.testing.assert_allclose(C.quat_to_matrix(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)


def test_world_matrices_reproduce_the_synthetic_baked_points(anim):
    """The exporters' chain (quaternion code) against the synthetic builder's explicit scipy products."""
    for m, mesh in enumerate(anim.meshes):
        loc = C.local_points(anim, m)
        w = C.world_matrices(anim, mesh.transform)
        np.testing.assert_allclose(C.apply(w, loc), mesh.points, atol=1e-5 * C.model_size(anim))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-300, 300, allow_nan=False), min_size=2, max_size=8),
       st.sampled_from([(-100.0, 0.0), (0.0, 50.0), (50.0, np.inf), (-np.inf, 0.0)]))
@example([0.0, -2.225073858507e-311], (-np.inf, 0.0))    # a subnormal weight: 1/σ overflowed to inf
def test_exact_targets_keep_the_sum_with_weights_in_0_1(ps, interval):
    """Sign split + σ normalisation must not change Σ w·deltas (D3) and keeps every weight in [0, 1]."""
    from mpeg4fa.animate.animation import DeformedCoord, MorphTarget

    lo, hi = interval
    w = overlap(np.array(ps), lo, hi)
    d = np.array([[0.1, -0.2, 0.3], [1.0, 0.0, -1.0]])
    coord = DeformedCoord(np.zeros((3, 3), np.float32),
                          [MorphTarget("fap04_x_m0_i0", 4, 0, 0, lo, hi, np.array([0, 2]), d.astype(np.float32))],
                          w[:, None])
    names, idx, dls, ww = C.exact_targets(coord)
    assert ww.min() >= 0 and ww.max() <= 1 + 1e-12
    got = sum(ww[:, j, None, None] * dls[j][None] for j in range(len(names)))
    want = w[:, None, None] * d.astype(np.float32).astype(np.float64)[None]
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert all(n.startswith("fap04_x_m0_i0") for n in names)


def test_check_refuses_nan_and_bad_shapes(anim, tmp_path):
    import copy

    bad = copy.copy(anim)
    bad.meshes = [copy.copy(m) for m in anim.meshes]
    pts = anim.meshes[0].points.copy()
    pts[2, 5, 1] = np.nan
    bad.meshes[0].points = pts
    with pytest.raises(ValidationError, match=r"mesh 0 'Skin': points holds a non-finite value at index \(2, 5, 1\)"):
        write(bad, tmp_path / "o", format="ply")                 # the sequences write the baked points
    with pytest.raises(ValidationError, match=r"mesh 0 'Skin': points holds a non-finite value"):
        write(bad, tmp_path / "x.glb", bake=True)
    bad.meshes[0].points = anim.meshes[0].points
    bad.coords = [copy.copy(c) for c in anim.coords]
    w = anim.coords[0].weights.copy()
    w[1, 2] = np.inf
    bad.coords[0].weights = w
    with pytest.raises(ValidationError, match=r"coord 0: weights holds a non-finite value at index \(1, 2\)"):
        write(bad, tmp_path / "x.glb")                           # the exact form writes the weights
    bad.coords[0] = copy.copy(anim.coords[0])
    bad.coords[0].targets = [copy.copy(t) for t in anim.coords[0].targets]
    tg = bad.coords[0].targets[1]
    d = np.asarray(tg.deltas).copy()
    d[0, 2] = np.nan
    tg.deltas = d
    with pytest.raises(ValidationError, match=rf"coord 0 target '{tg.name}': deltas holds a non-finite value at "
                                              r"index \(0, 2\)"):
        write(bad, tmp_path / "x.glb")                           # named although checked in one pass
    bad.coords = anim.coords
    bad.meshes[0].points = pts
    bad.meshes[0].points = pts[:3]
    with pytest.raises(ValidationError, match="expected \\(6, N, 3\\)"):
        write(bad, tmp_path / "o", format="obj")
    assert list(tmp_path.iterdir()) == []                   # nothing left behind


def test_unique_names_and_frame_names():
    assert C.unique_names(["Skin", "Skin", "", "a b", "1x"]) == ["Skin", "Skin_1", "mesh2", "a_b", "_1x"]
    assert C.frame_file_names(np.array([0, 7, 12]), ".obj") == ["frame_00000.obj", "frame_00007.obj",
                                                                 "frame_00012.obj"]
    assert C.frame_file_names(np.array([123456]), ".ply") == ["frame_123456.ply"]


def write_wav(path: Path, seconds: float = 0.5, rate: int = 16000) -> Path:
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(np.zeros(int(seconds * rate), np.int16).tobytes())
    return path


def test_read_audio(tmp_path):
    info = C.read_audio(write_wav(tmp_path / "a.wav", 0.5, 16000))
    assert (info.rate, info.channels, info.duration) == (16000, 1, 0.5)
    (tmp_path / "bad.wav").write_bytes(b"RIFFjunk")
    with pytest.raises(ExportError, match="not a PCM WAV"):
        C.read_audio(tmp_path / "bad.wav")
    with pytest.raises(ExportError, match="not found"):
        C.read_audio(tmp_path / "none.wav")


# ------------------------------------------------------------------------------------------- OBJ / PLY

def _read_obj(path: Path) -> tuple[dict[str, np.ndarray], list[str], int]:
    objs: dict[str, list] = {}
    cur = None
    mtls = []
    n_faces = 0
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "o":
            cur = parts[1]
            objs[cur] = []
        elif parts[0] == "v":
            objs[cur].append([float(x) for x in parts[1:4]])
        elif parts[0] == "usemtl":
            mtls.append(parts[1])
        elif parts[0] == "f":
            n_faces += 1
    return {k: np.array(v) for k, v in objs.items()}, mtls, n_faces


def test_obj_sequence(anim, tmp_path):
    out = tmp_path / "seq"
    files = write(anim, out, format="obj")
    names = [f"frame_{int(f):05d}.obj" for f in anim.frame_numbers]
    assert sorted(p.name for p in out.iterdir()) == sorted(names + ["materials.mtl"])
    assert [p.name for p in files[1:]] == names
    for t in (0, len(names) - 1):
        objs, mtls, n_faces = _read_obj(out / names[t])
        assert list(objs) == ["Skin", "Skin_copy", "Eye", "Teeth"] and mtls == list(objs)
        for mesh, (name, v) in zip(anim.meshes, objs.items()):
            np.testing.assert_allclose(v, mesh.points[t], rtol=1e-7, atol=1e-6)
        assert n_faces == sum(len(m.faces) for m in anim.meshes)
    mtl = (out / "materials.mtl").read_text()
    assert "newmtl Skin\n" in mtl and "Kd 0.9 0.7 0.6" in mtl and "Kd 0.5 0.5 0.9" in mtl


def test_obj_loads_in_trimesh_with_all_vertices(anim, tmp_path):
    import trimesh
    write(anim, tmp_path / "s", format="obj")
    scene = trimesh.load(tmp_path / "s" / "frame_00003.obj", process=False, force="scene")
    assert len(scene.geometry) == len(anim.meshes)
    got = sorted(round(float(np.sum(g.vertices)), 3) for g in scene.geometry.values())
    want = sorted(round(float(np.sum(m.points[0].astype(np.float64))), 3) for m in anim.meshes)
    assert got == want


def _read_ply(path: Path):
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    nv = int(next(h for h in header if h.startswith("element vertex")).split()[-1])
    nf = int(next(h for h in header if h.startswith("element face")).split()[-1])
    v = np.frombuffer(data, np.dtype([("p", "<f4", 3), ("c", "u1", 3)]), nv, end)
    off = end + nv * 15
    faces = []
    for i in range(nf):
        n, = struct.unpack_from("<B", data, off)
        idx = struct.unpack_from(f"<{n}i", data, off + 1)
        obj, = struct.unpack_from("<i", data, off + 1 + 4 * n)
        faces.append((idx, obj))
        off += 1 + 4 * n + 4
    assert off == len(data)
    return header, v, faces


def test_ply_sequence(anim, tmp_path):
    files = write(anim, tmp_path / "ply", format="ply")
    assert len(files) == anim.n_frames and files[0].name == "frame_00003.ply"
    header, v, faces = _read_ply(files[-1])
    np.testing.assert_array_equal(v["p"], np.concatenate([m.points[-1] for m in anim.meshes]))
    assert tuple(v["c"][0]) == (230, 178, 153)               # Skin colour 0.9 0.7 0.6 × 255, rounded
    assert "comment object 3 Teeth" in " ".join(header)
    n0 = anim.meshes[0].points.shape[1]
    assert faces[len(anim.meshes[0].faces)][1] == 1 and min(faces[len(anim.meshes[0].faces)][0]) >= n0


def test_ply_loads_in_trimesh(anim, tmp_path):
    import trimesh
    files = write(anim, tmp_path / "ply", format="ply")
    mesh = trimesh.load(files[0], process=False)
    np.testing.assert_array_equal(mesh.vertices, np.concatenate([m.points[0] for m in anim.meshes]))
    assert len(mesh.faces) == sum(len(m.faces) for m in anim.meshes)


def test_sequence_failure_leaves_nothing(anim, tmp_path, monkeypatch):
    from mpeg4fa.export import obj

    calls = {"n": 0}
    real = obj._fmt_rows

    def boom(*a):
        calls["n"] += 1
        if calls["n"] > 12:
            raise OSError(28, "No space left on device")
        return real(*a)

    monkeypatch.setattr(obj, "_fmt_rows", boom)
    with pytest.raises(ExportError, match="seq: cannot write: No space left on device"):
        write(anim, tmp_path / "seq", format="obj")
    assert list(tmp_path.iterdir()) == []


def test_progress_callback_sees_every_frame(anim, tmp_path):
    seen = []

    def bar(items, total, description):
        for x in items:
            seen.append((x, total, description))
            yield x

    write(anim, tmp_path / "p", format="ply", progress=bar)
    assert [s[0] for s in seen] == list(range(anim.n_frames)) and seen[0][1:] == (anim.n_frames, "PLY frames")


# ------------------------------------------------------------------------------------------- CLI helpers

def test_export_options_and_summary(anim, tmp_path):
    """The flags the decode command reuses: parsed by click, passed to the writers, summarised for --json."""
    import click
    from click.testing import CliRunner

    from mpeg4fa.cli.export_cmd import export_animation, export_options, format_summary

    got = {}

    @click.command()
    @click.argument("output", type=click.Path(path_type=Path))
    @export_options
    def cmd(output, format_, bake, max_targets, usd_skel, audio, meters_per_unit):
        got["summary"] = export_animation(anim, output, format_=format_, bake=bake, max_targets=max_targets,
                                          usd_skel=usd_skel, audio=audio, meters_per_unit=meters_per_unit,
                                          show_progress=False)
        click.echo(format_summary(got["summary"]))

    r = CliRunner().invoke(cmd, [str(tmp_path / "a.glb"), "--max-targets", "5"])
    assert r.exit_code == 0, r.output
    s = got["summary"]
    assert s["format"] == "glb" and s["files"][0]["bytes"] == (tmp_path / "a.glb").stat().st_size
    assert r.output.startswith("wrote 1 file, ") and "(glb)" in r.output
    r = CliRunner().invoke(cmd, [str(tmp_path / "seq"), "--format", "ply"])
    assert r.exit_code == 0 and len(got["summary"]["files"]) == anim.n_frames
    assert got["summary"]["bytes"] == sum(p.stat().st_size for p in (tmp_path / "seq").iterdir())
    r = CliRunner().invoke(cmd, [str(tmp_path / "b.glb"), "--max-targets", "-1"])
    assert r.exit_code == 2 and "max-targets" in r.output

    @click.command()
    @export_options(with_format=False)
    def cmd2(bake, max_targets, usd_skel, audio, meters_per_unit):
        got["flags"] = (bake, max_targets, usd_skel, audio, meters_per_unit)

    assert CliRunner().invoke(cmd2, ["--bake", "--usd-skel", "--meters-per-unit", "0.001"]).exit_code == 0
    assert got["flags"] == (True, None, True, None, 0.001)
    assert CliRunner().invoke(cmd2, ["--format", "glb"]).exit_code == 2


def test_quat_continuous_keeps_rotations_and_short_paths():
    q = np.array([[0, 0, 0, 1.0], [0, 0, -0.1, -0.995], [0, 0, 0.2, 0.98], [0, 0, -0.3, -0.954]])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    c = C.quat_continuous(q)
    assert np.all(np.sum(c[1:] * c[:-1], axis=1) > 0)
    np.testing.assert_allclose(C.quat_to_matrix(c), C.quat_to_matrix(q), atol=1e-12)
