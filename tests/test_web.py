"""Web player without a browser (issue 25): the web profile (≤ N morph targets, measured error), the page's
files, the CLI, and the local HTTP server (real sockets on 127.0.0.1).  tests/test_web_browser.py drives
Chromium."""

from __future__ import annotations

import json
import subprocess
import sys
import urllib.error
import urllib.request
import wave
from pathlib import Path

import numpy as np
import pytest

import mpeg4fa
from hypothesis import given, settings
from hypothesis import strategies as st

from mpeg4fa.errors import ExportError, ValidationError
from mpeg4fa.export._common import local_points
from mpeg4fa.web import serve, web_profile, write_site
from test_export_gltf import evaluate, load, validate

MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))

#: "Hello, welcome." phoneme timings: the demo's fallback (so that no espeak-ng is needed).
from mpeg4fa.cli.demo_cmd import FALLBACK_TIMINGS as TIMINGS  # noqa: E402


def demo_stream(repeat: int = 1):
    """The demo's stream without espeak: lipsync of TIMINGS (said ``repeat`` times, 1.4 s each) plus its visual
    prosody (nods, brows, blinks: what mpeg4fa demo adds)."""
    from mpeg4fa.prosody import apply_prosody, from_timings
    from mpeg4fa.speech import lipsync, parse_timings

    rows = [line.split() for line in TIMINGS.splitlines()]
    text = "".join(f"{ph} {float(a) + 1.4 * k:.2f} {float(b) + 1.4 * k:.2f}\n" for k in range(repeat)
                   for ph, a, b in rows)
    timings = parse_timings(text, "<timings>")
    st = lipsync(timings, fps=25.0)
    apply_prosody(st, from_timings(timings), seed=0)
    return st


def write_wav(path: Path, seconds: float, rate: int = 16000) -> Path:
    t = np.arange(int(seconds * rate)) / rate
    pcm = (3000 * np.sin(2 * np.pi * 220 * t)).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(pcm.tobytes())
    return path


@pytest.fixture(scope="module")
def demo():
    st = demo_stream()
    return st, mpeg4fa.decode(mpeg4fa.load_model(None), st)


@pytest.fixture(scope="module")
def all_faps():
    """Every low-level FAP moving (sines of different periods): far more than 64 independent targets."""
    from mpeg4fa.fap.stream import FapStream

    n = 100
    st = FapStream.empty(n, fps=25.0, name="all")
    t = np.arange(n) / 25.0
    for f in range(3, 69):
        if f in (48, 49, 50):                       # head rotation: rigid transforms, not morph targets
            continue
        st.set_fap(f, (150 * np.sin(2 * np.pi * t * (0.3 + 0.05 * f) + f)).astype(np.float32))
    return st, mpeg4fa.decode(mpeg4fa.load_model(None), st)


def rebuild(anim, prof, c: int) -> np.ndarray:
    """Local points (T, N, 3) of Coordinate c from the profile's targets (neutral + Σ ω·B)."""
    names, idx, dls, w = prof.targets[c][:4]
    neutral = np.asarray(anim.coords[c].neutral, np.float64)
    basis = np.zeros((len(names), len(neutral), 3))
    for j in range(len(names)):
        basis[j, idx[j]] = dls[j]
    return neutral + (np.asarray(w, np.float64) @ basis.reshape(len(names), -1)).reshape(anim.n_frames, -1, 3)


_EXACT: dict[tuple[int, int], tuple] = {}


def coord_error(anim, prof, c: int) -> float:
    """Max per-vertex distance between the profile's rebuilt points and the decoder's local points."""
    m = next(k for k, x in enumerate(anim.meshes) if x.coord == c)
    key = (id(anim), c)
    if key not in _EXACT or _EXACT[key][0] is not anim:        # (the animation kept: ids are not reused)
        _EXACT[key] = (anim, local_points(anim, m, slice(0, anim.n_frames)))
    return float(np.linalg.norm(rebuild(anim, prof, c) - _EXACT[key][1], axis=2).max())


# ------------------------------------------------------------------------------ profile

def test_demo_stream_stays_exact_under_64(demo):
    st, anim = demo
    prof = web_profile(anim)                          # default 64
    skin = prof.coords[0]
    assert skin.exact > 64 and skin.kept <= 64 and skin.method == "reduced"   # exact: 394 on the default model
    assert prof.error_max == 0.0 and prof.targets_max <= 64
    assert coord_error(anim, prof, 0) < 1e-3          # (float32 deltas) — the goal is ≤ 0.1 mm


def test_svd_error_is_measured_and_shrinks(all_faps):
    st, anim = all_faps
    errs = {}
    for k in (8, 64):
        prof = web_profile(anim, k)
        skin = prof.coords[0]
        assert skin.method == "svd" and skin.kept == k and prof.targets_max <= k
        got = coord_error(anim, prof, 0)              # independent reconstruction vs the decoder's points
        assert got == pytest.approx(skin.error_max, rel=1e-3, abs=1e-4)
        w = prof.targets[0][3]
        assert np.abs(w).max() <= 1 + 1e-6            # targets scaled so that weights lie in [-1, 1]
        errs[k] = skin.error_max
    assert errs[8] > errs[64]
    assert errs[64] < 0.5           # mm; every FAP moving independently (the goal ≤ 0.1 mm is on the demo)


def test_stream_basis_beats_model_basis(all_faps):
    """Eckart–Young: the stream's own SVD is the best rank-k fit in the RMS sense."""
    _, anim = all_faps
    s, m = web_profile(anim, 16).coords[0], web_profile(anim, 16, basis="model").coords[0]
    assert m.method == "svd" and s.error_rms <= m.error_rms + 1e-9
    assert coord_error(anim, web_profile(anim, 16, basis="model"), 0) == pytest.approx(m.error_max, rel=1e-3)


@settings(max_examples=25, deadline=None)
@given(frames=st.integers(2, 30), k=st.integers(1, 8), model_basis=st.booleans())
def test_profile_error_property(frames, k, model_basis):
    """Property (synthetic animation: shared Coordinate, split-sign weights, transforms): the reported error
    is the independent reconstruction's, at most k targets, and k ≥ the exact count reproduces exactly."""
    from mpeg4fa.testing.animations import synthetic_animation

    anim = synthetic_animation(n_frames=frames)
    prof = web_profile(anim, k, basis="model" if model_basis else "stream")
    for c in prof.coords:
        assert c.kept <= k and c.error_max >= c.error_rms >= 0
        got = coord_error(anim, prof, c.coord)
        assert got == pytest.approx(c.error_max, rel=1e-3, abs=1e-5)
        if c.method != "svd":
            assert got < 1e-4


def test_bad_options(demo):
    _, anim = demo
    with pytest.raises(ExportError):
        web_profile(anim, 0)
    with pytest.raises(ExportError):
        web_profile(anim, 8, basis="pca")


# ------------------------------------------------------------------------------ the page's files

def test_site_files_and_glb(all_faps, tmp_path):
    st, anim = all_faps
    rep = write_site(anim, tmp_path / "site", stream=st, audio=write_wav(tmp_path / "a.wav", 2.4), max_targets=32)
    site = tmp_path / "site"
    assert set(rep.files) == {"index.html", "face.glb", "face-data.js", "audio.wav", "player.js", "player.css",
                              "three.bundle.js", "LICENSE-three.txt"}
    assert "MIT License" in (site / "LICENSE-three.txt").read_text()
    html = (site / "index.html").read_text()
    assert 'type="module"' not in html and "http" not in html      # classic scripts, nothing fetched
    doc, blob = load(site / "face.glb")
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            assert len(prim.get("targets", [])) <= 32
    assert doc["extras"]["mpeg4fa"]["form"] == "web" and doc["extras"]["audio"]["uri"] == "audio.wav"
    assert rep.exact_glb_bytes > 0       # (dense SVD targets: this stream's web GLB is the larger one)
    # the GLB read back independently (TRS · weights) against the decoder, in model units
    got = evaluate(doc, blob, anim.times)
    worst = max(float(np.linalg.norm(got[m] / 0.001 - mesh.points, axis=2).max()) for m, mesh in enumerate(anim.meshes))
    assert worst <= rep.profile.error_max * 1.01 + 1e-3
    data = json.loads((site / "face-data.js").read_text().split("=", 1)[1].rstrip().rstrip(";"))
    assert data["fps"] == 25.0 and data["frames"] == anim.n_frames and data["audio"] == "audio.wav"
    assert len(data["curves"]["names"]) == 10 and all(len(v) == anim.n_frames for v in data["curves"]["values"])
    validate(site / "face.glb")


def test_morph_normals(demo, tmp_path):
    st, anim = demo
    rep = write_site(anim, tmp_path / "n", stream=st, normals=True, measure_exact=False)
    doc, _ = load(tmp_path / "n" / "face.glb")
    skin = next(m for m in doc["meshes"] if len(m["primitives"][0].get("targets", [])) > 10)
    prim = skin["primitives"][0]
    assert "NORMAL" in prim["attributes"] and all("NORMAL" in t for t in prim["targets"])
    assert all("NORMAL" in m["primitives"][0]["attributes"] for m in doc["meshes"])
    plain = write_site(anim, tmp_path / "p", stream=st)
    assert rep.glb_bytes > plain.glb_bytes
    assert plain.glb_bytes < plain.exact_glb_bytes / 2   # the demo: unused targets dropped, equal ones merged
    validate(tmp_path / "n" / "face.glb")


# ------------------------------------------------------------------------------ CLI

@pytest.fixture(scope="module")
def stream_file(tmp_path_factory):
    from mpeg4fa.fap import write_fap

    d = tmp_path_factory.mktemp("web")
    write_fap(demo_stream(), d / "demo.fap")
    return d / "demo.fap", write_wav(d / "demo.wav", 1.6)


def run(*args, **kw):
    return subprocess.run([MPEG4FA, *map(str, args)], capture_output=True, text=True, timeout=120, **kw)


def test_cli_writes_page(stream_file, tmp_path):
    fap, wav = stream_file
    r = run("web", fap, "--audio", wav, "-o", tmp_path / "site")
    assert r.returncode == 0, r.stderr
    assert "web profile: at most" in r.stdout and "error max" in r.stdout and "exact form" in r.stdout
    short = write_wav(tmp_path / "short.wav", 0.5)
    r = run("web", fap, "--audio", short, "-o", tmp_path / "s2")
    assert r.returncode == 0 and "ends before the stream" in r.stderr
    r = run("web", fap, "--audio", wav, "-o", tmp_path / "site", "--json", "--max-targets", "8")
    out = json.loads(r.stdout)
    assert out["profile"]["targets_max"] <= 8 and out["glb_bytes"] == (tmp_path / "site" / "face.glb").stat().st_size
    assert out["three"] == "0.187.0"


def test_cli_errors(stream_file, tmp_path):
    fap, wav = stream_file
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"RIFF....not a wav")
    r = run("web", fap, "--audio", bad, "-o", tmp_path / "site")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and ": error: " in r.stderr
    assert not (tmp_path / "site").exists() and "Traceback" not in r.stderr
    r = run("web", tmp_path / "missing.fap", "-o", tmp_path / "site")
    assert r.returncode == 2 and not (tmp_path / "site").exists()
    r = run("web", "-o", tmp_path / "site")                       # no stream and no --serve
    assert r.returncode == 2
    r = run("web", fap, "-o", tmp_path / "s2", "--max-targets", "2", "--max-error", "0.001", "--strict")
    assert r.returncode == 1 and "exceeds --max-error" in r.stderr


# ------------------------------------------------------------------------------ HTTP server

def test_server_ranges(demo, tmp_path):
    st, anim = demo
    write_site(anim, tmp_path / "site", stream=st, audio=write_wav(tmp_path / "a.wav", 1.0), measure_exact=False)
    wav = (tmp_path / "site" / "audio.wav").read_bytes()
    with serve(tmp_path / "site").start() as srv:
        assert srv.url.startswith("http://127.0.0.1:") and srv.port > 0
        with urllib.request.urlopen(srv.url) as r:
            assert r.status == 200 and b"player.js" in r.read()
        req = urllib.request.Request(srv.url + "audio.wav", headers={"Range": "bytes=100-199"})
        with urllib.request.urlopen(req) as r:
            assert r.status == 206 and r.read() == wav[100:200]
            assert r.headers["Content-Range"] == f"bytes 100-199/{len(wav)}"
        req = urllib.request.Request(srv.url + "audio.wav", headers={"Range": "bytes=-10"})
        with urllib.request.urlopen(req) as r:
            assert r.read() == wav[-10:]
        with urllib.request.urlopen(srv.url + "face.glb") as r:
            assert r.headers["Content-Type"] == "model/gltf-binary"
        for path in ("nothing.js",):
            with pytest.raises(urllib.error.HTTPError):
                urllib.request.urlopen(srv.url + path)
    with pytest.raises(ValidationError):
        serve(tmp_path)                                          # no index.html there
    r = run("web", "--serve", "-o", tmp_path)
    assert r.returncode == 2 and r.stderr.startswith(f"{tmp_path}: error: no index.html")


@settings(max_examples=40, deadline=None)
@given(a=st.integers(0, 300), b=st.integers(0, 300), suffix=st.booleans())
def test_server_any_range(served, a, b, suffix):
    """Property: a byte range is answered with exactly those bytes (206) or refused (416)."""
    url, data = served
    header = f"bytes=-{a}" if suffix else f"bytes={a}-{b}"
    req = urllib.request.Request(url + "audio.wav", headers={"Range": header})
    try:
        with urllib.request.urlopen(req) as r:
            body = r.read()
            assert r.status in (200, 206)
    except urllib.error.HTTPError as exc:
        # RFC 9110 §14.1.2: a first position past the end, or a zero suffix length, cannot be satisfied
        assert exc.code == 416 and ((suffix and a == 0) or (not suffix and (a >= len(data) or b < a)))
        return
    assert r.status == 206
    if suffix:
        assert body == data[-a:]
    else:
        assert body == data[a:b + 1]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    d = tmp_path_factory.mktemp("srv")
    (d / "index.html").write_text("<!DOCTYPE html><title>x</title>")
    data = bytes(range(256)) * 1
    (d / "audio.wav").write_bytes(data)
    with serve(d).start() as srv:
        yield srv.url, data
