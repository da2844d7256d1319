"""The web player in a real browser (issue 25): Debian's headless Chromium driven by selenium through the
distribution's chromedriver (nothing downloads a browser), software WebGL2 (SwiftShader).

The page opens from file:// and from ``mpeg4fa web --serve``, plays with sound, the frame drawn at each
animation frame is the one at the audio element's clock, a frame shown in the browser matches mpeg4fa's own
renderer in the mouth region, and any console error fails the test.  ``MPEG4FA_WEB_SCREENSHOT=PATH`` saves
the page's screenshot there (docs/img/web_player.png is made that way).
"""

from __future__ import annotations

import base64
import io
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import mpeg4fa
from _support import optional
from mpeg4fa.web import write_site
from test_web import demo_stream, write_wav

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))
#: mouth-region bound (docs/web.md): share of pixels whose colour differs by more than LEVELS (0..255) between
#: the browser's unlit frame and mpeg4fa's unlit render of the same frame
MOUTH_BOUND, LEVELS = 0.03, 24


def _binaries() -> None:
    for path in (CHROMIUM, CHROMEDRIVER):
        if not (os.path.isfile(path) and os.access(path, os.X_OK)):
            optional("browser", f"{path} missing (apt-get install chromium chromium-driver)")


@pytest.fixture(scope="module")
def driver():
    _binaries()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--autoplay-policy=no-user-gesture-required", "--window-size=760,1000", "--disable-gpu-vsync"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    d.set_script_timeout(60)
    yield d
    d.quit()


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    st = demo_stream()
    anim = mpeg4fa.decode(mpeg4fa.load_model(None), st)
    folder = tmp_path_factory.mktemp("webpage") / "site"
    rep = write_site(anim, folder, stream=st, audio=write_wav(folder.parent / "a.wav", anim.duration + 0.2),
                     measure_exact=False)
    return st, anim, folder, rep


def console_errors(d) -> list[str]:
    logs = [e["message"] for e in d.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    return logs + list(d.execute_script("return window.mpeg4faPlayer ? window.mpeg4faPlayer.errors : ['no player']"))


def open_page(d, url: str, timeout: float = 60.0) -> None:
    d.get(url)
    t0 = time.monotonic()
    while not d.execute_script("return !!(window.mpeg4faPlayer && window.mpeg4faPlayer.ready)"):
        errs = console_errors(d)
        assert not errs, errs
        assert time.monotonic() - t0 < timeout, "the player did not get ready"
        time.sleep(0.1)
    assert not console_errors(d)


def canvas_image(d) -> np.ndarray:
    from PIL import Image

    url = d.execute_script("return document.getElementById('face').toDataURL('image/png')")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB"))


def weights_at(rep, anim, c: int, t: float) -> np.ndarray:
    """The GLB's weights of Coordinate c at time t (LINEAR between keys, held past the last)."""
    w = np.asarray(rep.profile.targets[c][3], np.float64)
    x = np.clip(t * anim.fps, 0, anim.n_frames - 1)
    i = min(int(np.floor(x)), anim.n_frames - 2)
    f = x - i
    return (1 - f) * w[i] + f * w[i + 1]


def test_opens_from_file_url(driver, demo):
    _, anim, folder, rep = demo
    open_page(driver, (folder / "index.html").as_uri() + "?size=256")
    n = driver.execute_script("return window.mpeg4faPlayer.morphTargets")
    assert 0 < n <= 64 and n == rep.profile.coords[0].kept
    info = driver.find_element("id", "info").text
    assert "web profile" in info and "0.187.0" in info


def test_plays_locked_to_the_audio_clock(driver, tmp_path):
    st = demo_stream(repeat=4)                          # 5.6 s: frames are slow in software WebGL
    anim = mpeg4fa.decode(mpeg4fa.load_model(None), st)
    folder = tmp_path / "site"
    rep = write_site(anim, folder, stream=st, audio=write_wav(tmp_path / "a.wav", anim.duration),
                     measure_exact=False)
    open_page(driver, (folder / "index.html").as_uri() + "?size=192&autoplay=1")
    t0 = time.monotonic()
    while driver.execute_script("return window.mpeg4faPlayer.playing") and time.monotonic() - t0 < 40:
        time.sleep(0.2)
    wall = time.monotonic() - t0
    samples = driver.execute_script("return window.mpeg4faPlayer.samples")
    assert not console_errors(driver)
    assert len(samples) >= 3, samples
    audio = np.array([s["audio"] for s in samples])
    mixer = np.array([s["mixer"] for s in samples])
    clock = np.array([s["wall"] for s in samples])
    # the whole clip played (the sound ran to its end) and the drawn frames spread over it, at the audio's rate
    final = driver.execute_script("return window.mpeg4faPlayer.state()")
    assert final["audio"] >= anim.times[-1] and wall >= anim.duration * 0.8
    run = np.flatnonzero(audio > 0)[0]                   # (the sound starts once its first data are decoded)
    assert len(audio) - run >= 3 and clock[-1] - clock[run] > 2.0, (audio, clock)
    rate = (audio[-1] - audio[run]) / (clock[-1] - clock[run])
    assert 0.85 < rate < 1.15, (rate, audio, clock)
    # each drawn frame: mixer time = audio time within one frame, and the morph weights drawn are the GLB's
    # weights at the audio time
    frame = 1.0 / anim.fps
    assert np.all(np.abs(mixer - np.minimum(audio, anim.times[-1])) < frame)
    for s in samples:
        want = weights_at(rep, anim, 0, s["audio"])
        got = np.asarray(s["weights"])
        assert got.shape == want.shape and np.abs(got - want).max() < 1e-3, (s["audio"], np.abs(got - want).max())


def test_screenshot_matches_renderer(driver, demo, tmp_path):
    from mpeg4fa import spec
    from mpeg4fa.render import Renderer
    from mpeg4fa.render.camera import project

    st, anim, folder, _ = demo
    size = 256
    i = int(np.argmax(st.values[:, 2]))                   # the widest open jaw (FAP 3)
    open_page(driver, (folder / "index.html").as_uri() + f"?size={size}&unlit=1")
    shown = driver.execute_script(f"return window.mpeg4faPlayer.showAt({anim.times[i]})")
    assert shown == pytest.approx(anim.times[i])
    web = canvas_image(driver).astype(np.int16)
    assert web.shape == (size, size, 3) and not console_errors(driver)
    with Renderer(anim, size=size, lighting=False, cull=False) as r:
        ref, neutral = r.frame_index(i).astype(np.int16), r.frame_index(0).astype(np.int16)
        cam = r.camera
    # the mouth region: the lip feature points (group 8) and the chin (2.1), projected, with a margin
    labels = [p for p in spec.FEATURE_POINT_LABELS if p.startswith("8.")] + ["2.1"]
    pts = anim.feature_points[[spec.fdp_index(p) for p in labels]]
    uv = project(pts[np.isfinite(pts).all(axis=1)], cam, size, size)
    (c0, r0), (c1, r1) = uv.min(0) - 8, uv.max(0) + 8
    box = (slice(max(int(r0), 0), int(r1) + 1), slice(max(int(c0), 0), int(c1) + 1))

    def share(a, b):
        return float((np.abs(a[box] - b[box]).max(axis=2) > LEVELS).mean())

    same, other = share(web, ref), share(web, neutral)
    print(f"mouth region {web[box].shape[:2]}: {same:.4f} of pixels differ from the renderer's frame {i}, "
          f"{other:.4f} from its neutral frame")
    assert same <= MOUTH_BOUND and other >= 5 * max(same, 1e-3)
    # the page as a user sees it (lit, with the panel), saved for the docs when asked
    docs = os.environ.get("MPEG4FA_WEB_SCREENSHOT")
    open_page(driver, (folder / "index.html").as_uri() + f"?size={512 if docs else 256}")
    driver.execute_script(f"window.mpeg4faPlayer.showAt({anim.times[i]})")
    time.sleep(0.3)
    shot = tmp_path / "web_player.png"
    driver.save_screenshot(str(shot))
    assert shot.stat().st_size > 10_000 and not console_errors(driver)
    if docs:
        shutil.copyfile(shot, docs)


def wait_for(d, expr: str, timeout: float = 20.0):
    """Poll a JavaScript expression until it is truthy (frames take long in software WebGL)."""
    t0 = time.monotonic()
    while not (v := d.execute_script("return " + expr)):
        assert time.monotonic() - t0 < timeout, f"timed out waiting for {expr}"
        time.sleep(0.1)
    return v


def test_pause_scrub_and_panel(driver, demo):
    _, anim, folder, _ = demo
    open_page(driver, (folder / "index.html").as_uri() + "?size=192")
    d = driver
    assert d.execute_script("return window.mpeg4faPlayer.state().time") == 0
    d.execute_script("const s = document.getElementById('scrub'); s.value = '0.8';"
                     "s.dispatchEvent(new Event('input'))")
    wait_for(d, "Math.abs(window.mpeg4faPlayer.state().drawn - 0.8) < 1e-6")   # the frame at 0.8 s drawn
    st = d.execute_script("return window.mpeg4faPlayer.state()")
    assert st["time"] == pytest.approx(0.8) and st["audio"] == pytest.approx(0.8, abs=0.05) and not st["playing"]
    d.find_element("id", "play").click()                                       # a real click: play
    wait_for(d, "window.mpeg4faPlayer.state().audio > 0.9")
    d.execute_script("document.getElementById('play').click()")                # pause
    st = d.execute_script("return window.mpeg4faPlayer.state()")
    assert not st["playing"] and st["time"] > 0.9
    time.sleep(0.4)
    st2 = d.execute_script("return window.mpeg4faPlayer.state()")
    assert not st2["playing"] and st2["time"] == st["time"] and st2["audio"] == pytest.approx(st["time"], abs=0.02)
    # a press on the curves panel at a quarter of its width seeks to a quarter of the clip
    d.execute_script("const p = document.getElementById('curves'), r = p.getBoundingClientRect();"
                     "const o = {clientX: r.left + r.width / 4, clientY: r.top + r.height / 2, bubbles: true};"
                     "p.dispatchEvent(new PointerEvent('pointerdown', o));"
                     "window.dispatchEvent(new PointerEvent('pointerup', o));")
    st = d.execute_script("return window.mpeg4faPlayer.state()")
    assert st["time"] == pytest.approx(st["total"] / 4, abs=0.01)
    assert not console_errors(d)


def test_serve_command(driver, demo):
    _, _, folder, _ = demo
    proc = subprocess.Popen([MPEG4FA, "web", "--serve", "-o", str(folder), "--port", "0"],
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        assert "serving" in line and "http://127.0.0.1:" in line, line
        url = line.split(" on ", 1)[1].split()[0]
        open_page(driver, url + "?size=192&autoplay=1")
        time.sleep(1.0)
        assert driver.execute_script("return window.mpeg4faPlayer.state().audio") > 0.2
        assert not console_errors(driver)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.parametrize("kind", ["candide", "mediapipe"])
def test_imported_models(driver, realdata, tmp_path, kind):
    from mpeg4fa.fap import write_fap

    src = {"candide": ["import", "candide", realdata / "candide" / "candide3_stripped.wfm"],
           "mediapipe": ["import", "obj", realdata / "mediapipe" / "canonical_face_model.obj"]}[kind]
    model = tmp_path / f"{kind}.wrl"
    r = subprocess.run([MPEG4FA, *map(str, src), "-o", str(model)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    write_fap(demo_stream(), tmp_path / "s.fap")
    r = subprocess.run([MPEG4FA, "web", str(tmp_path / "s.fap"), "-m", str(model), "-o", str(tmp_path / "site"),
                        "--max-targets", "16", "-q"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    open_page(driver, (tmp_path / "site" / "index.html").as_uri() + "?size=192&autoplay=1")
    n = driver.execute_script("return window.mpeg4faPlayer.morphTargets")
    assert 0 < n <= 16
    # no sound: a wall clock plays the clip to its end, then stops there
    wait_for(driver, "!window.mpeg4faPlayer.state().playing", timeout=30)
    st = driver.execute_script("return window.mpeg4faPlayer.state()")
    assert st["time"] == pytest.approx(st["total"]) and st["audio"] is None and not console_errors(driver)
    img = canvas_image(driver)
    bg = np.round(np.array([0.80, 0.82, 0.85]) * 255)
    assert (np.abs(img - bg).max(axis=2) > 30).mean() > 0.05      # the face is drawn, not an empty page
