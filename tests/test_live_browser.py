"""The web player's live mode in a real browser (issue 26): Debian's headless Chromium (selenium + the
distribution's chromedriver, SwiftShader WebGL2) opens the page ``mpeg4fa serve`` serves, says a text and plays
a .fap file: frames arrive, the mouth moves (morph weights read from the page and the mouth region of the
canvas), every drawn frame is the one at the audio clock, and no console error appears.
``MPEG4FA_LIVE_SCREENSHOT=PATH`` saves the page's screenshot while it speaks (docs/img/live_player.png)."""

from __future__ import annotations

import base64
import io
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mpeg4fa.fap import write_fap
from test_live import _espeak
from test_web import demo_stream
from test_web_browser import _binaries, driver  # noqa: F401  (the module's browser fixture)

MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))
#: the mouth region of the canvas (fractions of width and height) and how much of it must change while speaking
MOUTH = (slice(int(0.66 * 320), int(0.86 * 320)), slice(int(0.36 * 320), int(0.64 * 320)))
MOVED_SHARE = 0.02


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    _binaries()
    _espeak()
    fap = tmp_path_factory.mktemp("live") / "demo.fap"
    write_fap(demo_stream(), fap)
    p = subprocess.Popen([MPEG4FA, "serve", "--port", "0", str(fap)], stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    assert "serving the live player on " in line, line + (p.stderr.read() if p.poll() is not None else "")
    url = line.split(" on ", 1)[1].split(" ", 1)[0]
    yield url
    p.terminate()
    assert p.wait(30) == 0


def _canvas(d) -> np.ndarray:
    from PIL import Image

    uri = d.execute_script("return document.getElementById('face').toDataURL('image/png')")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))).convert("RGB"), np.int16)


def _wait(d, script, limit=90.0):
    t0 = time.time()
    while time.time() - t0 < limit:
        v = d.execute_script(script)
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for: {script} ({d.execute_script('return mpeg4faLive.state()')})")


def _errors(d):
    logs = [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
    return logs + d.execute_script("return mpeg4faLive.errors")


def test_live_face_speaks_in_the_browser(driver, live):  # noqa: F811
    d = driver
    d.get(live + "?size=320&unlit=1")
    _wait(d, "return window.mpeg4faLive && mpeg4faLive.ready && mpeg4faLive.connected && mpeg4faLive.hello")
    time.sleep(0.5)
    neutral = _canvas(d)
    d.execute_script("mpeg4faLive.say('Open wide and say aah. Papa was amazed!')")
    moved = 0.0
    t0 = time.time()
    while time.time() - t0 < 60:
        st = d.execute_script("return mpeg4faLive.state()")
        if st["request"] and st["request"]["ended"] and st["queued"] == 0:
            break
        img = _canvas(d)
        share = float((np.abs(img - neutral).max(axis=2)[MOUTH] > 24).mean())
        moved = max(moved, share)
        time.sleep(0.15)
    st = d.execute_script("return mpeg4faLive.state()")
    assert st["request"]["source"] == "text" and st["request"]["ended"]
    assert st["frames"] > 40 and st["drawn"] > 3
    assert moved > 0, moved                                 # the canvas changed while speaking
    # the received frame that opens the jaw most, drawn on its own, against the neutral face
    k = d.execute_script("const h = mpeg4faLive.history, jaw = (m) => (m.fap.find((x) => x[0] === 3) || [3, 0])[1];"
                         "let best = 0; h.forEach((m, i) => { if (jaw(m) > jaw(h[best])) best = i; }); return best;")
    d.execute_script("mpeg4faLive.show(null)")
    rest = _canvas(d)
    d.execute_script(f"mpeg4faLive.show(mpeg4faLive.history[{k}])")
    open_ = _canvas(d)
    if os.environ.get("MPEG4FA_LIVE_SCREENSHOT"):
        Path(os.environ["MPEG4FA_LIVE_SCREENSHOT"]).write_bytes(d.get_screenshot_as_png())
    assert np.abs(rest - neutral).max() <= 2                  # show(null) is the neutral face again
    mouth = float((np.abs(open_ - rest).max(axis=2)[MOUTH] > 24).mean())
    outside = float((np.abs(open_ - rest).max(axis=2)[:int(0.4 * 320)] > 24).mean())
    assert mouth > MOVED_SHARE and mouth > 3 * outside, (mouth, outside)   # the mouth opened, the rest stayed
    samples = d.execute_script("return mpeg4faLive.samples.map(s => [s.t, s.frame, s.audio, s.weights, s.received])")
    w = np.array([s[3] for s in samples])
    assert w.shape[1] == 64 and np.ptp(w, axis=0).max() > 0.05   # the morph weights move
    # the face is locked to the audio clock: each drawn frame is the last one at or before the audio time
    assert all(s[2] for s in samples), "the audio clock was not used"
    times = np.array(d.execute_script("return mpeg4faLive.history.map((m) => m.t)"))
    for t, drawn, _, _, received in samples:      # ... among the frames the page had received when it drew
        seen = times[:received]
        assert drawn <= t + 1e-6 and not np.any((seen > drawn + 1e-6) & (seen <= t - 1e-6)), (t, drawn)
    # frames handled after their time: none normally; a page starved by software WebGL on a loaded machine
    # handles its messages late, so a few are tolerated
    late = d.execute_script("return mpeg4faLive.late")
    assert late <= 0.1 * len(times), (late, len(times))
    assert not _errors(d)


def test_live_page_plays_a_file(driver, live):  # noqa: F811
    d = driver
    d.get(live + "?size=200&play=demo.fap")
    _wait(d, "return window.mpeg4faLive && mpeg4faLive.request && mpeg4faLive.request.ended")
    st = d.execute_script("return mpeg4faLive.state()")
    assert st["request"]["source"] == "file" and not st["request"]["audioClock"]
    assert st["frames"] == demo_stream().n_frames
    assert not _errors(d)
