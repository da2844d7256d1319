"""ARKit-rig GLBs in the web player (issue 25 with the rig bridges of issue 24): ``mpeg4fa web STREAM --rig
arkit`` and ``mpeg4fa web face.glb`` write the player for the model with the 52 ARKit blendshapes; in headless
Chromium the page loads it, the morph weights drawn at a frame are the rig's weights of that frame
(:func:`mpeg4fa.rigs.stream_to_curves`), the mouth opens where jawOpen is high, and no console error appears."""

from __future__ import annotations

import base64
import io
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mpeg4fa.fap import write_fap
from mpeg4fa.rigs import load_rig, stream_to_curves
from mpeg4fa.web.glbsite import glb_json, glb_summary
from test_web import demo_stream
from test_web_browser import _binaries, driver  # noqa: F401  (the module's browser fixture)

MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))
ARKIT = load_rig("arkit").shapes


def run(*args):
    return subprocess.run([MPEG4FA, *map(str, args)], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def sites(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rigweb")
    write_fap(demo_stream(), tmp / "demo.fap")
    r = run("web", tmp / "demo.fap", "--rig", "arkit", "-o", tmp / "rig")
    assert r.returncode == 0, r.stderr
    assert "arkit rig: at most 52 morph targets" in r.stdout
    r = run("decode", tmp / "demo.fap", "-o", tmp / "face.glb", "--rig", "arkit")
    assert r.returncode == 0, r.stderr
    r = run("web", tmp / "face.glb", "-o", tmp / "given", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["targets_max"] == 52
    return tmp


def _data(folder: Path) -> dict:
    text = (folder / "face-data.js").read_text()
    return json.loads(text.split("=", 1)[1].strip().rstrip(";"))


def test_rig_page_files(sites):
    d = _data(sites / "rig")
    assert d["rig"] == "arkit" and d["targets"] == 52 and d["profile"] is None and d["camera"] is not None
    doc = glb_json((sites / "rig" / "face.glb").read_bytes())
    s = glb_summary(doc)
    assert s["target_names"] == list(ARKIT) and s["animations"] == 1
    assert s["duration"] == pytest.approx(demo_stream().times[-1], abs=1e-6)
    g = _data(sites / "given")
    assert g["camera"] is None and g["targets"] == 52 and g["srgbColors"]      # framed in the page


def test_bad_glb_input(tmp_path):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF\x01\x00\x00\x00" + bytes(12))
    r = run("web", bad, "-o", tmp_path / "site")
    assert r.returncode == 2 and r.stderr.strip() == f"{bad}:@4: error: glTF version 1 (the player reads 2)"
    assert not (tmp_path / "site").exists()
    r = run("web", bad, "--rig", "arkit", "-o", tmp_path / "site")
    assert r.returncode == 2 and "--rig and -m do not apply" in r.stderr


def _canvas(d) -> np.ndarray:
    from PIL import Image

    uri = d.execute_script("return document.getElementById('face').toDataURL('image/png')")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))).convert("RGB"), np.int16)


@pytest.mark.parametrize("site", ["rig", "given"])
def test_rig_page_in_the_browser(driver, sites, site):  # noqa: F811
    _binaries()
    d = driver
    d.get((sites / site / "index.html").as_uri() + "?size=256&unlit=1")
    t0 = time.time()
    while not d.execute_script("return window.mpeg4faPlayer && mpeg4faPlayer.ready") and time.time() - t0 < 60:
        time.sleep(0.2)
    assert d.execute_script("return mpeg4faPlayer.morphTargets") == 52
    st = demo_stream()
    curves = stream_to_curves(st, load_rig("arkit"))
    w = np.clip(curves.weights, 0, 1)
    jaw = ARKIT.index("jawOpen")
    k = int(np.argmax(w[:, jaw]))
    assert w[k, jaw] > 0.1
    d.execute_script("mpeg4faPlayer.showAt(0)")
    rest = _canvas(d)
    d.execute_script(f"mpeg4faPlayer.showAt({float(st.times[k])})")
    open_ = _canvas(d)
    drawn = np.array(d.execute_script("return mpeg4faPlayer.weights()"))
    np.testing.assert_allclose(drawn, w[k], atol=1e-5)        # the rig's weights of frame k, as drawn
    mouth = (np.abs(open_ - rest).max(axis=2)[int(0.62 * 256):int(0.9 * 256), int(0.3 * 256):int(0.7 * 256)] > 24)
    # the given GLB is framed by the player's default camera (the whole head): its mouth is a smaller part of
    # the crop than in the rig page's close framing; at least 1 % of the crop's pixels change visibly
    assert mouth.mean() > 0.01, mouth.mean()
    logs = [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
    assert not logs and not d.execute_script("return mpeg4faPlayer.errors")
