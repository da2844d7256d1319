"""Rig bridges (issue 24): ARKit-52, Oculus visemes, Rhubarb cues, glTF with a named rig.

Known answers come from the mapping files read here with tomllib (weight × the row's FAP values), from the
decoder (model.deform) for baked targets, and from hand-built captures and GLBs."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from _support import optional

import mpeg4fa
from mpeg4fa import spec
from mpeg4fa.fap import read_fap, write_fap
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.rigs import (ARKIT_ANGLES, ARKIT_NAMES, OCULUS_NAMES, curves_to_stream, load_rig, parse_arkit_csv,
                          stream_to_curves)

ROOT = Path(__file__).resolve().parents[1]
CLI = str(Path(sys.executable).with_name("mpeg4fa"))
CHECKER = ROOT / "tools" / "gltf" / "check_gltf.cjs"
REAL = ROOT.parent / "shared" / "realdata"
TABLE = tomllib.loads((ROOT / "facedefs" / "rigs" / "arkit.toml").read_text())


def run(*args, ok=True):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if ok:
        assert r.returncode == 0, r.stderr
    return r


def row(name: str) -> np.ndarray:
    v = np.zeros(68)
    for k, x in TABLE["shape"][name]["faps"].items():
        v[spec.fap(k).id - 1] = x
    return v


def csv_text(rows: list[dict], header: list[str] | None = None) -> str:
    header = header or ["Timecode", "BlendShapeCount", *ARKIT_NAMES, *ARKIT_ANGLES]
    lines = [",".join(header)]
    for r in rows:
        lines.append(",".join(str(r.get(h, r.get("_tc", "") if h == "Timecode" else 0)) if h != "BlendShapeCount"
                              else "61" for h in header))
    return "\n".join(lines) + "\n"


def validate(*paths):
    if not (CHECKER.parent / "node_modules" / "gltf-validator").is_dir():
        optional("gltf-validator", "cd tools/gltf && npm install")
    r = subprocess.run(["node", str(CHECKER), *map(str, paths)], capture_output=True, text=True)
    reps = [json.loads(ln) for ln in r.stdout.splitlines() if ln.strip()]
    assert len(reps) == len(paths)
    for rep in reps:
        assert rep["numErrors"] == 0, rep["messages"][:5]
    return reps


# ----------------------------------------------------------------------------------------------- tables

def test_tables_load_with_sources():
    rig = load_rig("arkit")
    assert rig.shapes == list(ARKIT_NAMES) and len(rig.shapes) == 52
    assert all(rig.sources) and np.allclose(rig.matrix[rig.index("jawOpen")], row("jawOpen"))
    assert rig.matrix[rig.index("jawOpen"), 2] == 512          # open_jaw
    assert rig.matrix[rig.index("jawLeft"), 14] < 0 < rig.matrix[rig.index("jawRight"), 14]   # ∓shift_jaw
    oc = load_rig("oculus")
    assert oc.shapes == list(OCULUS_NAMES) and oc.numbers == list(range(15))
    hl = tomllib.loads((ROOT / "facedefs" / "highlevel.toml").read_text())
    assert oc.matrix[10, 2] == hl["viseme"]["10"]["faps"]["3"]     # aa = viseme 10's FAPs


def test_override_and_positioned_table_errors(tmp_path):
    p = tmp_path / "my.toml"
    p.write_text('rig = "arkit"\n[shape.jawOpen]\nfaps = { open_jaw = 300 }\nsource = "mine"\n')
    rig = load_rig("arkit", p)
    assert rig.matrix[rig.index("jawOpen")].tolist() == [0, 0, 300] + [0] * 65
    assert rig.matrix[rig.index("eyeBlinkLeft"), 18] == 1024          # other rows as shipped
    bad = tmp_path / "bad.toml"
    bad.write_text('rig = "arkit"\n\n[shape.jawOpen]\nfaps = { open_jawz = 300 }\n')
    with pytest.raises(mpeg4fa.errors.ParseError) as e:
        load_rig("arkit", bad)
    assert e.value.location() == f"{bad}:4:10"
    bad.write_text('rig = "arkit"\n[shape.jawOpn]\nfaps = {}\n')
    r = run("retarget", "x.fap", "-o", tmp_path / "o.csv", "--to", "arkit", "--map", bad, ok=False)
    assert r.returncode == 2 and "x.fap" in r.stderr or "error:" in r.stderr


# ----------------------------------------------------------------------------------------- ARKit -> FAP

def test_hand_built_capture_gives_known_faps(tmp_path):
    cap = tmp_path / "cap.csv"
    rows = [{"_tc": "10:00:00:00.000"},
            {"_tc": "10:00:00:06.000", "jawOpen": 0.5, "eyeBlinkLeft": 1.0, "HeadYaw": 0.1},
            {"_tc": "10:00:00:12.000", "mouthSmileLeft": 1.0, "browInnerUp": 0.25}]
    cap.write_text(csv_text(rows))
    out = tmp_path / "cap.fap"
    run("retarget", cap, "-o", out, "--from", "arkit", "--fps", 10)
    st = read_fap(out)
    assert st.n_frames == 3 and list(st.frame_numbers) == [0, 1, 2]          # 6 frames at 60 fps = 0.1 s
    expect1 = 0.5 * row("jawOpen") + 1.0 * row("eyeBlinkLeft")
    expect1[48] = 0.1 * 1e5                                                   # head_yaw, AU
    expect2 = row("mouthSmileLeft") + 0.25 * row("browInnerUp")
    for t, exp in ((0, np.zeros(68)), (1, expect1), (2, expect2)):
        got = np.where(st.mask[t], st.values[t], 0)
        assert np.abs(got - exp).max() <= 0.5, (t, np.flatnonzero(np.abs(got - exp) > 0.5) + 1)


def test_live_link_face_header(tmp_path):
    from mpeg4fa.rigs import read_arkit
    from mpeg4fa.rigs.capture import LIVE_LINK_NAMES

    header = ["Timecode", "BlendShapeCount", *LIVE_LINK_NAMES, *ARKIT_ANGLES]
    text = ",".join(header) + "\n" + "00:00:00:00.000,61," + ",".join(["0.25"] * 52 + ["0"] * 9) + "\n"
    p = tmp_path / "llf.csv"
    p.write_text(text)
    c = read_arkit(p)
    assert LIVE_LINK_NAMES[17] == "JawOpen" and c.present.all() and np.all(c.weights == 0.25)
    p.write_text(text.replace("Timecode,", "Timecode,jawOpen,", 1).replace("000,61,", "000,0.5,61,", 1))
    with pytest.raises(mpeg4fa.errors.ParseError, match="duplicate column 'JawOpen'"):
        read_arkit(p)
    st = FapStream.empty(1)
    st.set_fap(3, 100.0)
    write_fap(st, tmp_path / "s.fap")
    run("retarget", tmp_path / "s.fap", "-o", tmp_path / "s.csv", "--to", "arkit")
    assert (tmp_path / "s.csv").read_text().startswith("Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,")
    from mpeg4fa.rigs.capture import format_timecode

    assert format_timecode(1.9, 60) == "00:00:01:54.000"        # hypothesis found 53.000 (0.9 × 60 < 54)


def test_bounds_move_what_is_left_to_other_faps():
    rig = load_rig("arkit")
    w = np.zeros((1, 52))
    w[0, rig.index("eyeBlinkLeft")] = w[0, rig.index("eyeSquintLeft")] = 1.0
    from mpeg4fa.rigs import weights_to_faps

    f = weights_to_faps(rig, w)[0]
    assert f[18] <= spec.fap(19).documented_range[1] + 1e-6                  # close_t_l_eyelid ≤ 1080
    assert 1024 + 120 > 1080                                  # the plain sum would break the D10 range
    assert f[20] > 96 + 300                                                   # the lower lid takes the rest


def test_fap_to_arkit_recovers_weights():
    rig = load_rig("arkit")
    st = FapStream.empty(2)
    vals = 0.6 * row("jawOpen") + 0.3 * row("browDownLeft")
    for j in np.flatnonzero(vals):
        st.set_fap(int(j) + 1, vals[j])
    st.set_fap(48, 5000.0)
    c = stream_to_curves(st, rig)
    assert c.weights[1, rig.index("jawOpen")] == pytest.approx(0.6, abs=0.01)
    assert c.weights[1, rig.index("browDownLeft")] == pytest.approx(0.3, abs=0.01)
    others = np.delete(c.weights[1], [rig.index("jawOpen"), rig.index("browDownLeft")])
    assert others.max() < 0.02
    assert c.angles[1, ARKIT_ANGLES.index("HeadPitch")] == pytest.approx(0.05)
    back = curves_to_stream(c, rig, fps=25)
    assert np.abs(back.values[1, 2] - vals[2]) <= 6                           # open_jaw within 1 %


def test_csv_and_json_round_trip(tmp_path):
    st = FapStream.empty(5)
    st.set_fap(3, np.linspace(0, 400, 5))
    st.set_fap(31, 100.0)
    fap = tmp_path / "s.fap"
    write_fap(st, fap)
    for suffix in ("csv", "json"):
        out = tmp_path / f"s.{suffix}"
        run("retarget", fap, "-o", out, "--to", "arkit")
        back = tmp_path / f"b_{suffix}.fap"
        run("retarget", out, "-o", back, "--from", "arkit")
        b = read_fap(back)
        assert b.n_frames == 5 and np.abs(b.values[:, 2] - st.values[:, 2]).max() <= 15


@pytest.mark.parametrize("mutate, where, msg", [
    (lambda h, r: (h[:5] + ["jawOpne"] + h[6:], r), (1, None), "unknown column 'jawOpne'"),
    (lambda h, r: (h + ["jawOpen"], r), (1, None), "duplicate column 'jawOpen'"),
    (lambda h, r: (h, [dict(r[0], _tc="")] + r[1:]), (2, 1), "missing timecode"),
    (lambda h, r: (h, [r[0], dict(r[1], _tc="10:00:00:00.000")]), (3, 1), "does not increase"),
    (lambda h, r: (h, [r[0], dict(r[1], jawOpen="nan")]), (3, None), "jawOpen is nan"),
    (lambda h, r: (h, [r[0], dict(r[1], jawOpen=1.5)]), (3, None), "outside 0..1"),
])
def test_bad_captures_are_positioned(tmp_path, mutate, where, msg):
    header = ["Timecode", "BlendShapeCount", *ARKIT_NAMES, *ARKIT_ANGLES]
    rows = [{"_tc": "10:00:00:00.000"}, {"_tc": "10:00:00:01.000", "jawOpen": 0.5}]
    h, r = mutate(header, rows)
    text = csv_text(r, h)
    p = tmp_path / "bad.csv"
    p.write_text(text)
    out = tmp_path / "o.fap"
    res = run("retarget", p, "-o", out, "--from", "arkit", ok=False)
    assert res.returncode == 2 and not out.exists()
    first = res.stderr.splitlines()[0]
    line = text.splitlines()[where[0] - 1]
    cells = line.split(",")

    def col_of(k: int) -> int:
        return len(",".join(cells[:k])) + (2 if k else 1)

    if where[1] is not None:
        col = where[1]
    elif "jawOpne" in msg:
        col = col_of(h.index("jawOpne"))
    elif "duplicate" in msg:
        col = col_of(len(h) - 1)
    else:
        col = col_of(h.index("jawOpen"))
    assert first.startswith(f"{p}:{where[0]}:{col}: error:") and msg in first, first
    if "outside" in msg or "nan" in msg:
        res = run("retarget", p, "-o", out, "--from", "arkit", "--lenient", ok=True)
        assert "warning" in res.stderr and out.exists()


def test_json_errors_are_positioned(tmp_path):
    p = tmp_path / "cap.json"
    p.write_text('{"frames": [\n {"time": 0, "weights": {"jawOpen": 0.2}},\n {"time": 0.1, "weights": '
                 '{"jawOpen": 2.0}}\n]}\n')
    res = run("retarget", p, "-o", tmp_path / "o.fap", "--from", "arkit", ok=False)
    assert res.returncode == 2 and res.stderr.startswith(f"{p}:3:39: error: jawOpen = 2")
    text = '[{"time": 0, "blendShapes": {"jawOpen": 0.2, "jawOpenn": 0.1}}]'
    p.write_text(text)
    res = run("retarget", p, "-o", tmp_path / "o.fap", "--from", "arkit", ok=False)
    col = text.index("0.1") + 1                                 # the value of the unknown name
    assert res.returncode == 2 and f"{p}:1:{col}: error: unknown name 'jawOpenn'" in res.stderr


def test_capture_fuzz_never_crashes():
    rng = np.random.default_rng(5)
    base = csv_text([{"_tc": "00:00:00:00.000"}, {"_tc": "00:00:00:01.000", "jawOpen": 0.3}])
    for _ in range(150):
        b = bytearray(base.encode())
        for _ in range(rng.integers(1, 6)):
            b[rng.integers(len(b))] = rng.choice(list(b",:.0123456789ajn\n-e"))
        try:
            parse_arkit_csv(b.decode("utf-8", "replace"), "fuzz.csv")
        except mpeg4fa.errors.ParseError:
            pass


# ------------------------------------------------------------------------------ Oculus, timelines, Rhubarb

def test_fap1_viseme_to_oculus_and_rhubarb(tmp_path):
    st = FapStream.empty(3)
    st.mask[:, 0] = True
    st.viseme[0] = (0, 0, 0, 0)
    st.viseme[1] = (10, 0, 63, 0)            # aa, full
    st.viseme[2] = (1, 14, 21, 0)            # PP 21/63, ou (63 - 21)/63 (D5)
    fap = tmp_path / "v.fap"
    write_fap(st, fap)
    run("retarget", fap, "-o", tmp_path / "v.json", "--to", "oculus")
    doc = json.loads((tmp_path / "v.json").read_text())
    w = np.array([f["weights"] for f in doc["frames"]])
    assert doc["names"] == list(OCULUS_NAMES) and w[0, 0] == 1 and w[1, 10] == 1
    assert w[2, 1] == pytest.approx(1 / 3, abs=1e-6) and w[2, 14] == pytest.approx(2 / 3, abs=1e-6)
    run("retarget", fap, "-o", tmp_path / "v.tsv", "--to", "rhubarb")
    assert (tmp_path / "v.tsv").read_text().split("\n")[:3] == ["0.00\tX", "0.04\tD", "0.08\tF"]
    run("retarget", fap, "-o", tmp_path / "v_cues.json", "--to", "rhubarb")
    cues = json.loads((tmp_path / "v_cues.json").read_text())["mouthCues"]
    assert [c["value"] for c in cues] == ["X", "D", "F"] and cues[-1]["end"] == 0.12


def test_low_level_vowel_is_a_viseme_mixture():
    oc = load_rig("oculus")
    st = FapStream.empty(2)
    for j in np.flatnonzero(oc.matrix[10]):                  # 40 % of aa's low-level FAPs (highlevel.toml)
        st.set_fap(int(j) + 1, np.array([0.0, 0.4]) * oc.matrix[10, j])
    w = stream_to_curves(st, oc).weights
    assert w[0, 0] == pytest.approx(1.0, abs=1e-3)
    assert w[1, 10] == pytest.approx(0.4, abs=0.02) and w[1, 0] == pytest.approx(0.6, abs=0.02)
    assert np.delete(w[1], [0, 10]).max() < 0.02


def test_viseme_timelines_to_faps(tmp_path):
    oc = load_rig("oculus")
    az = tmp_path / "az.json"
    az.write_text(json.dumps([{"VisemeId": 0, "AudioOffset": 0}, {"VisemeId": 2, "AudioOffset": 2_000_000},
                              {"VisemeId": 21, "AudioOffset": 4_000_000}]))
    out = tmp_path / "az.fap"
    run("retarget", az, "-o", out, "--from", "oculus", "--fps", 10)
    st = read_fap(out)
    assert st.n_frames == 6                     # 0 .. 0.4 s + one frame
    aa = oc.matrix[10]
    assert np.abs(st.values[2, 2] - aa[2]).max() <= 1                         # frame 2 = 0.2 s = aa
    assert np.abs(st.values[1, 2] - aa[2] / 2) <= 1                           # cross-fade sil -> aa
    po = tmp_path / "po.marks"
    po.write_text('{"time":0,"type":"viseme","value":"sil"}\n{"time":100,"type":"viseme","value":"p"}\n'
                  '{"time":100,"type":"word","value":"x"}\n{"time":300,"type":"viseme","value":"a"}\n')
    run("retarget", po, "-o", tmp_path / "po.fap", "--from", "oculus", "--fps", 10, "--highlevel")
    hv = read_fap(tmp_path / "po.fap")
    assert hv.mask[:, 0].all() and hv.viseme[1, 0] == 1 and hv.viseme[3, 0] == 10 and hv.viseme[3, 2] == 63
    po.write_text('{"time":0,"type":"viseme","value":"zz"}\n')
    r = run("retarget", po, "-o", tmp_path / "x.fap", "--from", "oculus", ok=False)
    assert r.returncode == 2 and r.stderr.startswith(f"{po}:1:")


# ---------------------------------------------------------------------------------------------- glTF

@pytest.fixture(scope="module")
def lipsync_fap(tmp_path_factory):
    d = tmp_path_factory.mktemp("rigs")
    st = FapStream.empty(4)
    for j, v in enumerate(row("jawOpen")):
        if v:
            st.set_fap(j + 1, np.array([0, 0.5, 1.0, 0.2]) * v)
    st.set_fap(49, np.array([0, 2000, 4000, 0.0]))
    p = d / "s.fap"
    write_fap(st, p)
    return p


def test_decode_rig_arkit_glb(tmp_path, lipsync_fap):
    import pygltflib

    out = tmp_path / "face.glb"
    run("decode", lipsync_fap, "-o", out, "--rig", "arkit")
    validate(out)
    gl = pygltflib.GLTF2().load_binary(str(out))
    moving = [m for m in gl.meshes if m.extras.get("targetNames")]
    assert moving and all(m.extras["targetNames"] == list(ARKIT_NAMES) for m in moving)
    assert all(len(m.primitives[0].targets) == 52 for m in moving)
    model = mpeg4fa.load_model(None)
    exp = np.asarray(model.deform({j + 1: v for j, v in enumerate(row("jawOpen")) if v})[0]) - \
        np.asarray(model.deform({})[0])
    from test_export_gltf import accessor, load

    doc, blob = load(out)
    skin = next(i for i, m in enumerate(doc["meshes"]) if m["name"] == model.meshes[0].name)
    got = accessor(doc, blob, doc["meshes"][skin]["primitives"][0]["targets"][ARKIT_NAMES.index("jawOpen")]["POSITION"])
    assert np.abs(got - exp).max() < 1e-3
    anim = doc["animations"][0]
    paths = {c["target"]["path"] for c in anim["channels"]}
    assert paths == {"weights", "rotation", "translation"}
    rot = next(c for c in anim["channels"] if c["target"]["path"] == "rotation")
    assert doc["nodes"][rot["target"]["node"]]["name"] == "Head"
    q = accessor(doc, blob, anim["samplers"][rot["sampler"]]["output"])
    angle = 2 * np.arccos(np.clip(np.abs(q[:, 3]), 0, 1))
    assert angle == pytest.approx([0, 0.02, 0.04, 0], abs=1e-4)          # head_yaw 0, 2000, 4000 AU = 1e-5 rad
    assert np.abs(q[2, 1]) == pytest.approx(np.sin(0.02), abs=1e-4)      # about the vertical axis
    w = accessor(doc, blob, anim["samplers"][next(c for c in anim["channels"]
                                                  if c["target"]["path"] == "weights")["sampler"]]["output"])
    assert w.reshape(4, 52)[:, ARKIT_NAMES.index("jawOpen")] == pytest.approx([0, 0.5, 1, 0.2], abs=0.01)


def _avatar(path: Path, names: list[str]):
    """A two-triangle GLB whose morph targets carry ``names`` plus one foreign name."""
    import pygltflib as G

    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    idx = np.array([0, 1, 2, 1, 3, 2], np.uint16)
    all_names = names + ["blink_custom"]
    deltas = [np.full((4, 3), 0.01 * (k + 1), np.float32) for k in range(len(all_names))]
    blob = pos.tobytes() + idx.tobytes() + b"".join(d.tobytes() for d in deltas)
    views = [G.BufferView(buffer=0, byteOffset=0, byteLength=48, target=34962),
             G.BufferView(buffer=0, byteOffset=48, byteLength=12, target=34963)]
    accs = [G.Accessor(bufferView=0, componentType=G.FLOAT, count=4, type="VEC3", min=[0, 0, 0], max=[1, 1, 0]),
            G.Accessor(bufferView=1, componentType=G.UNSIGNED_SHORT, count=6, type="SCALAR")]
    targets = []
    for k, d in enumerate(deltas):
        views.append(G.BufferView(buffer=0, byteOffset=60 + 48 * k, byteLength=48))
        accs.append(G.Accessor(bufferView=len(views) - 1, componentType=G.FLOAT, count=4, type="VEC3",
                               min=d.min(0).tolist(), max=d.max(0).tolist()))
        targets.append({"POSITION": len(accs) - 1})
    gl = G.GLTF2(scene=0, scenes=[G.Scene(nodes=[0])], nodes=[G.Node(name="Avatar", mesh=0)],
                 meshes=[G.Mesh(name="Head", primitives=[G.Primitive(attributes=G.Attributes(POSITION=0),
                                                                     indices=1, targets=targets)],
                                weights=[0.0] * len(all_names), extras={"targetNames": all_names})],
                 accessors=accs, bufferViews=views, buffers=[G.Buffer(byteLength=len(blob))])
    gl.set_binary_blob(blob)
    gl.save_binary(str(path))
    return blob


@pytest.mark.parametrize("names, rig", [(list(ARKIT_NAMES), "arkit"), (["jawOpen", "mouthClose", "eyeBlinkLeft"],
                                                                       "arkit"),
                                        ([f"viseme_{n}" for n in OCULUS_NAMES], "oculus")])
def test_onto_avatar(tmp_path, lipsync_fap, names, rig):
    from test_export_gltf import accessor, load

    av = tmp_path / "avatar.glb"
    blob0 = _avatar(av, names)
    out = tmp_path / "animated.glb"
    r = run("retarget", lipsync_fap, "--onto", av, "-o", out, "--json")
    rep = json.loads(r.stdout)
    assert rep["rig"] == rig and rep["nodes"] == ["Avatar"]
    if len(names) == 3:
        assert "warning" in r.stderr and "mouthFunnel" in r.stderr and "3 of the arkit shapes" in r.stderr
    validate(out)
    doc, blob = load(out)
    assert blob[:len(blob0)] == blob0                                  # meshes' data untouched
    ch = doc["animations"][-1]["channels"][0]
    samp = doc["animations"][-1]["samplers"][ch["sampler"]]
    w = accessor(doc, blob, samp["output"]).reshape(4, len(names) + 1)
    assert np.all(w[:, -1] == 0)                                       # the foreign target stays 0
    if rig == "arkit":
        j = names.index("jawOpen")
        assert w[:, j] == pytest.approx([0, 0.5, 1.0, 0.2], abs=0.02)
    no = tmp_path / "none.glb"
    _avatar(no, ["smile"])
    r = run("retarget", lipsync_fap, "--onto", no, "-o", tmp_path / "x.glb", ok=False)
    assert r.returncode == 2 and "no morph target" in r.stderr and not (tmp_path / "x.glb").exists()


# ------------------------------------------------------------------------------------- real streams

def test_round_trip_on_xface_streams():
    if not (REAL / "xface").is_dir():
        optional("realdata", "../shared/realdata is not beside the checkout")
    rig = load_rig("arkit")
    for name in ("joy", "anger"):
        st = read_fap(REAL / "xface" / f"{name}.fap", lenient=True)
        c = stream_to_curves(st, rig)
        assert c.weights.min() >= 0 and c.weights.max() <= 1
        back = curves_to_stream(c, rig, fps=st.fps)
        from mpeg4fa.rigs import effective_faps

        f = effective_faps(st)
        cov = rig.covered
        err = np.abs(back.values[:, cov] - f[:, cov])
        assert np.median(err) <= 2 and err.mean() < 10          # FAP units (MNS ≈ 0.03 mm)


# ------------------------------------------------------------------------------ properties and fuzz

from hypothesis import given, settings, strategies as hst  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(hst.lists(hst.floats(0, 1, allow_nan=False), min_size=52, max_size=52),
       hst.floats(0, 86000, allow_nan=False), hst.floats(-3, 3, allow_nan=False))
def test_csv_write_read_property(tmp_path_factory, weights, t0, yaw):
    from mpeg4fa.rigs import Curves, read_arkit, write_arkit_csv

    d = tmp_path_factory.mktemp("prop")
    w = np.array([weights, weights[::-1]])
    ang = np.zeros((2, 9))
    ang[:, 0] = yaw
    c = Curves(np.array([t0, t0 + 0.04]), w, list(ARKIT_NAMES), np.ones(52, bool), ang, list(ARKIT_ANGLES),
               np.ones(9, bool))
    write_arkit_csv(c, d / "p.csv")
    back = read_arkit(d / "p.csv")
    assert np.abs(back.weights - w).max() <= 5e-7 and np.abs(back.angles - ang).max() <= 5e-7
    assert back.times == pytest.approx([0.0, 0.04], abs=2e-5)


@settings(max_examples=60, deadline=None)
@given(hst.recursive(hst.none() | hst.booleans() | hst.integers(-10**6, 10**6) | hst.floats(allow_nan=False)
                     | hst.text(max_size=5), lambda ch: hst.lists(ch, max_size=4)
                     | hst.dictionaries(hst.text(max_size=4), ch, max_size=4), max_leaves=20))
def test_position_json_reads_what_json_writes(value):
    from mpeg4fa.rigs import _jsonpos

    text = json.dumps(value, indent=1)
    got, pos = _jsonpos.loads(text, "<t>")
    assert got == json.loads(text)


def test_json_capture_fuzz_never_crashes():
    from mpeg4fa.rigs.capture import parse_arkit_json

    rng = np.random.default_rng(7)
    base = '{"frames": [{"time": 0, "weights": {"jawOpen": 0.2}}, {"time": 0.1, "weights": {"jawOpen": 0.4}}]}'
    for _ in range(200):
        b = bytearray(base.encode())
        for _ in range(rng.integers(1, 5)):
            b[rng.integers(len(b))] = rng.choice(list(b'{}[]":,.0123456789tjN-e '))
        try:
            parse_arkit_json(b.decode("utf-8", "replace"), "fuzz.json")
        except mpeg4fa.errors.ParseError:
            pass


def test_docs_table_matches_the_mapping():
    """docs/rigs.md's ARKit table lists each shape's FAP values as facedefs/rigs/arkit.toml has them."""
    text = (ROOT / "docs" / "rigs.md").read_text(encoding="utf-8")
    for s, name in enumerate(ARKIT_NAMES):
        r = row(name)
        cells = ", ".join(f"{j + 1} {spec.fap(j + 1).name} {r[j]:+g}" for j in np.flatnonzero(r))
        assert f"| {s + 1} | `{name}` | {cells} |" in text, name
