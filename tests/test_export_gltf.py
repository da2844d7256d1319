"""glTF export (issue 6): Khronos validator, and an independent numpy evaluation of the exported morph
weights and TRS channels at every frame time against the decoder's baked points (within 1e-5 of the model
size).  The reader below parses GLB/glTF bytes itself (no pygltflib, no mpeg4fa code)."""

from __future__ import annotations

import base64
import json
import shutil
import struct
import subprocess
import wave
from pathlib import Path

import numpy as np
import pytest

from mpeg4fa.errors import ExportError, ValidationError
from mpeg4fa.export import write
from mpeg4fa.testing.animations import synthetic_animation

ROOT = Path(__file__).resolve().parents[1]
CHECKER = ROOT / "tools" / "gltf" / "check_gltf.cjs"
COMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
DTYPE = {5126: "<f4", 5125: "<u4", 5123: "<u2", 5121: "u1"}


@pytest.fixture(scope="module")
def anim():
    return synthetic_animation(n_frames=10)


# ------------------------------------------------------------------------------- independent reader

def load(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    if data[:4] == b"glTF":
        magic, version, length = struct.unpack_from("<4sII", data, 0)
        assert version == 2 and length == len(data)
        jlen, jtype = struct.unpack_from("<II", data, 12)
        assert jtype == 0x4E4F534A
        doc = json.loads(data[20:20 + jlen])
        off = 20 + jlen
        blen, btype = struct.unpack_from("<II", data, off) if off < len(data) else (0, 0x004E4942)
        assert btype == 0x004E4942
        return doc, data[off + 8:off + 8 + blen]
    doc = json.loads(data)
    uri = doc["buffers"][0]["uri"] if doc.get("buffers") else "data:,"
    return doc, base64.b64decode(uri.split(",", 1)[1])


def accessor(doc: dict, blob: bytes, i: int) -> np.ndarray:
    a = doc["accessors"][i]
    n, k, dt = a["count"], COMP[a["type"]], np.dtype(DTYPE[a["componentType"]])
    if "bufferView" in a:
        bv = doc["bufferViews"][a["bufferView"]]
        out = np.frombuffer(blob, dt, n * k, bv.get("byteOffset", 0) + a.get("byteOffset", 0)).reshape(n, k)
        out = out.astype(np.float64)
    else:
        out = np.zeros((n, k))
    if "sparse" in a:
        sp = a["sparse"]
        ib, vb = doc["bufferViews"][sp["indices"]["bufferView"]], doc["bufferViews"][sp["values"]["bufferView"]]
        idx = np.frombuffer(blob, DTYPE[sp["indices"]["componentType"]], sp["count"], ib.get("byteOffset", 0))
        assert np.all(np.diff(idx.astype(np.int64)) > 0)
        out[idx] = np.frombuffer(blob, dt, sp["count"] * k, vb.get("byteOffset", 0)).reshape(-1, k)
    return out


def quat_matrix(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def evaluate(doc: dict, blob: bytes, times: np.ndarray) -> dict[int, np.ndarray]:
    """World points (T, N, 3) of every node carrying extras.mesh_instance, from TRS · morph weights."""
    nodes = doc["nodes"]
    n_t = len(times)
    trs = {i: {"translation": np.tile(n.get("translation", [0, 0, 0]), (n_t, 1)),
               "rotation": np.tile(n.get("rotation", [0, 0, 0, 1]), (n_t, 1)),
               "scale": np.tile(n.get("scale", [1, 1, 1]), (n_t, 1)), "weights": None}
           for i, n in enumerate(nodes)}
    for anim in doc.get("animations", []):
        for ch in anim["channels"]:
            s = anim["samplers"][ch["sampler"]]
            inp = accessor(doc, blob, s["input"])[:, 0]
            np.testing.assert_allclose(inp, times, rtol=1e-6)            # one key per decoded frame
            out = accessor(doc, blob, s["output"])
            node, path = ch["target"]["node"], ch["target"]["path"]
            trs[node][path] = out.reshape(n_t, -1)
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}

    def local(i, t):
        m = np.eye(4)
        m[:3, :3] = quat_matrix(trs[i]["rotation"][t]) @ np.diag(trs[i]["scale"][t])
        m[:3, 3] = trs[i]["translation"][t]
        return m

    def world(i, t):
        m = local(i, t)
        while i in parent:
            i = parent[i]
            m = local(i, t) @ m
        return m

    result = {}
    for i, n in enumerate(nodes):
        if "mesh" not in n:
            continue
        prim = doc["meshes"][n["mesh"]]["primitives"][0]
        base = accessor(doc, blob, prim["attributes"]["POSITION"])
        targets = [accessor(doc, blob, t["POSITION"]) for t in prim.get("targets", [])]
        w = trs[i]["weights"]
        pts = np.empty((n_t, len(base), 3))
        for t in range(n_t):
            p = base.copy()
            for j, d in enumerate(targets):
                p += (w[t, j] if w is not None else 0.0) * d
            m = world(i, t)
            pts[t] = p @ m[:3, :3].T + m[:3, 3]
        result[n["extras"]["mesh_instance"]] = pts
    return result


def size(anim) -> float:
    allp = np.concatenate([m.points.reshape(-1, 3) for m in anim.meshes])
    return float(np.linalg.norm(allp.max(0) - allp.min(0)))


def assert_matches(anim, path: Path) -> dict:
    doc, blob = load(path)
    got = evaluate(doc, blob, anim.times)
    assert sorted(got) == list(range(len(anim.meshes)))
    tol = 1e-5 * size(anim)
    for m, mesh in enumerate(anim.meshes):
        err = np.abs(got[m] - mesh.points).max()
        assert err <= tol, f"mesh {m} {mesh.name}: max error {err} > {tol}"
    return doc


def validate(path: Path) -> dict:
    if shutil.which("node") is None or not (CHECKER.parent / "node_modules" / "gltf-validator").is_dir():
        from _support import optional

        optional("gltf-validator", "Khronos gltf-validator not installed (cd tools/gltf && npm install)")
    r = subprocess.run(["node", str(CHECKER), str(path)], capture_output=True, text=True, timeout=60)
    report = json.loads(r.stdout.splitlines()[0])
    assert report["numErrors"] == 0 and r.returncode == 0, report["messages"]
    assert report["numWarnings"] == 0, report["messages"]
    return report


# ------------------------------------------------------------------------------- tests

def test_exact_glb_reproduces_decoder_and_validates(anim, tmp_path):
    path = tmp_path / "face.glb"
    assert write(anim, path) == [path]
    doc = assert_matches(anim, path)
    report = validate(path)
    assert report["hasMorphTargets"] and report["animationCount"] == 1
    # Target names carry FAP name and interval; negative parts are split off; weights within [0, 1].
    skin = doc["meshes"][doc["nodes"][[n.get("extras", {}).get("mesh_instance") for n in doc["nodes"]].index(0)]
                         ["mesh"]]
    names = skin["extras"]["targetNames"]
    assert "fap04_lower_t_midlip_m0_i1" in names and "fap04_lower_t_midlip_m0_i0_neg" in names
    assert "fap03_open_jaw_m0_i0" in names and "viseme01_PP_m0_i0" in names
    assert len(names) == len(skin["primitives"][0]["targets"])
    _, blob = load(path)
    for a in doc["animations"][0]["samplers"]:
        out = accessor(doc, blob, a["output"])
        if doc["accessors"][a["output"]]["type"] == "SCALAR":
            assert out.min() >= 0 and out.max() <= 1 + 1e-6


def test_shared_coord_and_only_moving_channels(anim, tmp_path):
    path = tmp_path / "face.glb"
    write(anim, path)
    doc, _ = load(path)
    by_inst = {n["extras"]["mesh_instance"]: n for n in doc["nodes"] if "extras" in n and "mesh" in n}
    p0 = doc["meshes"][by_inst[0]["mesh"]]["primitives"][0]
    p1 = doc["meshes"][by_inst[1]["mesh"]]["primitives"][0]
    assert p0["attributes"]["POSITION"] == p1["attributes"]["POSITION"]   # one Coordinate, two instances
    assert p0["targets"] == p1["targets"]
    names = [n.get("name") for n in doc["nodes"]]
    head, jaw = names.index("Head"), names.index("Jaw")
    assert names.index("Head_pivot") in doc["nodes"][head]["children"]
    paths = {(c["target"]["node"], c["target"]["path"]) for c in doc["animations"][0]["channels"]}
    assert (head, "rotation") in paths and (head, "translation") not in paths and (head, "scale") not in paths
    assert {(jaw, "rotation"), (jaw, "translation"), (jaw, "scale")} <= paths
    # Head: static translation t + c = (0, 1, 0.5) + (0, -10, 0).
    np.testing.assert_allclose(doc["nodes"][head]["translation"], [0, -9, 0.5], atol=1e-6)


def test_instances_with_one_material_share_one_mesh(tmp_path):
    a = synthetic_animation(n_frames=4)
    a.meshes[1].color = a.meshes[0].color
    write(a, tmp_path / "s.glb")
    doc = assert_matches(a, tmp_path / "s.glb")
    by_inst = {n["extras"]["mesh_instance"]: n for n in doc["nodes"] if "mesh" in n}
    assert by_inst[0]["mesh"] == by_inst[1]["mesh"] and by_inst[0] is not by_inst[1]
    assert len(doc["meshes"]) == len(a.meshes) - 1


def test_meters_per_unit_scales_the_root(anim, tmp_path):
    write(anim, tmp_path / "mm.glb", meters_per_unit=0.001)
    doc, blob = load(tmp_path / "mm.glb")
    got = evaluate(doc, blob, anim.times)
    for m, mesh in enumerate(anim.meshes):
        np.testing.assert_allclose(got[m], mesh.points * 0.001, atol=1e-8 * size(anim))
    assert doc["nodes"][0]["scale"] == [0.001] * 3 and doc["extras"]["mpeg4fa"]["meters_per_unit"] == 0.001
    with pytest.raises(ExportError, match="meters_per_unit"):
        write(anim, tmp_path / "x.glb", meters_per_unit=0.0)


def test_gltf_json_embedded(anim, tmp_path):
    path = tmp_path / "face.gltf"
    write(anim, path)
    assert path.read_bytes()[:1] == b"{"
    assert_matches(anim, path)
    validate(path)


def test_bake_mode(anim, tmp_path):
    path = tmp_path / "bake.glb"
    write(anim, path, bake=True)
    doc = assert_matches(anim, path)
    validate(path)
    _, blob = load(path)
    for s in doc["animations"][0]["samplers"]:
        w = accessor(doc, blob, s["output"]).reshape(anim.n_frames, -1)
        assert w.shape[1] == anim.n_frames - 1
        assert np.all((w != 0).sum(1) <= 1) and np.all(w.max(1)[1:] == 1.0)   # one-hot per frame
    assert doc["extras"]["mpeg4fa"]["form"] == "bake"


def test_max_targets_drops_unused_then_bakes(anim, tmp_path):
    notes: list = []
    write(anim, tmp_path / "a.glb", max_targets=5, diagnostics=notes)
    doc = assert_matches(anim, tmp_path / "a.glb")
    skin_mesh = next(m for m in doc["meshes"] if "viseme01_PP_m0_i0" in m.get("extras", {}).get("targetNames", []))
    assert "viseme10_aa_m0_i0" not in skin_mesh["extras"]["targetNames"]          # never moved: dropped
    assert len(skin_mesh["extras"]["targetNames"]) == 5
    assert notes and notes[0].code == "gltf-targets-reduced"
    notes.clear()
    write(anim, tmp_path / "b.glb", max_targets=2, diagnostics=notes)
    assert [d.code for d in notes] == ["gltf-bake-fallback"]
    assert_matches(anim, tmp_path / "b.glb")
    validate(tmp_path / "b.glb")


def test_max_targets_merges_equal_weight_tracks(tmp_path):
    """Two targets driven identically (as D7 mirroring does for left/right FAPs) merge exactly into one."""
    a = synthetic_animation(n_frames=8)
    c = a.coords[0]
    j_jaw = [t.name for t in c.targets].index("fap03_open_jaw_m0_i0")
    j_pp = [t.name for t in c.targets].index("viseme01_PP_m0_i0")
    w = c.weights.copy()
    pp = c.targets[j_pp]
    pp.hi = c.targets[j_jaw].hi                               # same σ, and the same track as open_jaw
    w[:, j_pp] = w[:, j_jaw]
    c.weights = w
    # Expected points: the old baked points plus the chain's linear part applied to the local change,
    # with the chain from the synthetic builder's explicit scipy products (not the exporter's code).
    from mpeg4fa.testing.animations import _matrix

    change = (w[:, j_pp] - synthetic_animation(n_frames=8).coords[0].weights[:, j_pp])
    for mesh in a.meshes[:2]:
        pts = mesh.points.astype(np.float64)
        for t in range(a.n_frames):
            m, k = np.eye(4), mesh.transform
            while k >= 0:
                tr = a.transforms[k]
                m = _matrix(tr.translation[t], tr.center, tr.rotation[t], tr.scale_orientation, tr.scale[t]) @ m
                k = tr.parent
            pts[t, pp.indices] += change[t] * pp.deltas.astype(np.float64) @ m[:3, :3].T
        mesh.points = pts.astype(np.float32)
    notes: list = []
    write(a, tmp_path / "m.glb", max_targets=4, diagnostics=notes)
    doc = assert_matches(a, tmp_path / "m.glb")
    names = next(m for m in doc["meshes"] if "targetNames" in m.get("extras", {}))["extras"]["targetNames"]
    assert "fap03_open_jaw_m0_i0+viseme01_PP_m0_i0" in names and len(names) == 4
    assert [d.code for d in notes] == ["gltf-targets-reduced"]
    validate(tmp_path / "m.glb")


def test_audio_recorded_in_extras(anim, tmp_path):
    wav = tmp_path / "speech.wav"
    with wave.open(str(wav), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(22050)
        w.writeframes(bytes(2 * 22050))
    write(anim, tmp_path / "a.glb", audio=wav)
    doc, _ = load(tmp_path / "a.glb")
    audio = doc["extras"]["audio"]
    assert audio["uri"] == "speech.wav" and audio["sampleRate"] == 22050 and audio["duration"] == 1.0
    with pytest.raises(ExportError, match="audio file not found"):
        write(anim, tmp_path / "b.glb", audio=tmp_path / "missing.wav")
    assert not (tmp_path / "b.glb").exists()


def test_failure_leaves_nothing(anim, tmp_path, monkeypatch):
    from mpeg4fa.export import gltf

    def boom(*a, **k):
        raise OSError(5, "I/O error")

    monkeypatch.setattr(gltf, "write_glb", boom)
    with pytest.raises(ExportError, match="cannot write"):
        write(anim, tmp_path / "x.glb")
    assert list(tmp_path.iterdir()) == []


def test_pygltflib_reads_the_file_back(anim, tmp_path):
    """Our own GLB container/serialiser against pygltflib's reader (binary blob and document identical)."""
    import pygltflib

    path = tmp_path / "face.glb"
    write(anim, path)
    gl = pygltflib.GLTF2().load(str(path))
    doc, blob = load(path)
    assert gl.binary_blob() == blob and len(gl.accessors) == len(doc["accessors"])
    assert [n.name for n in gl.nodes] == [n.get("name") for n in doc["nodes"]]
    assert gl.meshes[0].extras["targetNames"] == doc["meshes"][0]["extras"]["targetNames"]


def test_static_mesh_without_transforms(tmp_path):
    """A single frame, no Transforms: the Face node holds the mesh directly and nothing is animated."""
    a = synthetic_animation(n_frames=1)
    path = tmp_path / "one.glb"
    write(a, path)
    assert_matches(a, path)
    validate(path)


def test_bad_max_targets(anim, tmp_path):
    with pytest.raises(ExportError, match="max_targets"):
        write(anim, tmp_path / "x.glb", max_targets=-1)
    bad = synthetic_animation(n_frames=3)
    bad.times = bad.times[::-1].copy()
    with pytest.raises(ValidationError, match="increase strictly"):
        write(bad, tmp_path / "x.glb")


# ------------------------------------------------------------------------------- property test

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

@settings(max_examples=25, deadline=None)
@given(st.integers(1, 4), st.integers(0, 3), st.data())
def test_random_animations_round_trip(tmp_path_factory, n_frames, n_targets, data):
    """Random Transform chains (center, scaleOrientation, non-uniform scale, rotation) and random signed
    weights: the GLB evaluated independently equals points computed here with explicit 4×4 products."""
    from scipy.spatial.transform import Rotation

    from mpeg4fa.animate.animation import AnimatedMesh, Animation, DeformedCoord, MorphTarget, TransformTrack
    from mpeg4fa.testing.animations import _matrix

    rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
    n = 5
    neutral = rng.normal(size=(n, 3)).astype(np.float32)
    targets = []
    for j in range(n_targets):
        idx = np.sort(rng.choice(n, data.draw(st.integers(1, n)), replace=False))
        targets.append(MorphTarget(f"fap{3 + j:02d}_x_m0_i0", 3 + j, 0, 0, -50.0, 50.0, idx,
                                   (rng.normal(size=(len(idx), 3)) * 0.01).astype(np.float32)))
    weights = rng.uniform(-60, 60, size=(n_frames, n_targets))
    tracks = []
    for k in range(data.draw(st.integers(0, 2))):
        so = np.r_[rng.normal(size=3), rng.uniform(-3, 3)]
        tracks.append(TransformTrack(f"T{k}", k - 1, rng.normal(size=3), so, rng.normal(size=(n_frames, 3)),
                                     Rotation.random(n_frames, rng).as_quat(),
                                     rng.uniform(0.3, 2.0, size=(n_frames, 3)), True))
    coord = DeformedCoord(neutral, targets, weights)
    local = np.repeat(neutral[None].astype(np.float64), n_frames, 0)
    for j, tg in enumerate(targets):
        local[:, tg.indices] += weights[:, j, None, None] * tg.deltas.astype(np.float64)
    pts = np.empty_like(local)
    for t in range(n_frames):
        m = np.eye(4)
        for tr in reversed(tracks):                            # innermost last in the list: apply it first
            m = _matrix(tr.translation[t], tr.center, tr.rotation[t], tr.scale_orientation, tr.scale[t]) @ m
        pts[t] = local[t] @ m[:3, :3].T + m[:3, 3]
    frames = np.arange(n_frames, dtype=np.int64) * 2
    a = Animation(frames, frames / 30.0, 30.0,
                  [AnimatedMesh("m", np.array([[0, 1, 2], [2, 3, 4]], np.int32), pts.astype(np.float32), 0,
                                len(tracks) - 1)], [coord], tracks)
    path = tmp_path_factory.mktemp("prop") / "p.glb"
    write(a, path)
    doc, blob = load(path)
    got = evaluate(doc, blob, a.times)[0]
    assert np.abs(got - pts).max() <= 1e-5 * (1 + size(a))
