"""The three applications under examples/ (issue 26), each started with its one command: PlayMail (text with
emoticons -> an MP4 message with the face and voice), Help desk (typed questions -> a streamed talking answer
from a rule table) and News reader (a text file read aloud paragraph by paragraph, in the browser)."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
import websockets

from test_live import _espeak

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES / "helpdesk"))
sys.path.insert(0, str(EXAMPLES / "newsreader"))

from helpdesk import Answers  # noqa: E402
from newsreader import paragraphs  # noqa: E402


def _start(script: Path, *args) -> tuple[subprocess.Popen, str]:
    p = subprocess.Popen([sys.executable, str(script), "--port", "0", *map(str, args)], stderr=subprocess.PIPE,
                         text=True)
    line = p.stderr.readline()
    assert " on http://127.0.0.1:" in line, line + (p.stderr.read() if p.poll() is not None else "")
    return p, line.split(" on ", 1)[1].split(" ", 1)[0]


def _stop(p: subprocess.Popen) -> None:
    p.terminate()
    assert p.wait(30) == 0


def test_playmail_writes_a_talking_mp4(tmp_path):
    _espeak()
    import imageio_ffmpeg

    out = tmp_path / "message.mp4"
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    r = subprocess.run([sys.executable, str(EXAMPLES / "playmail" / "playmail.py"), "Hi Anna :-) see you soon!",
                        "-o", str(out), "--size", "64"], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr
    assert "emoticons :-)" in r.stdout
    assert out.stat().st_size > 1000 and out.with_suffix(".html").read_text().count("message.mp4") == 1
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(out)], capture_output=True,
                           text=True)
    assert "Video: h264" in probe.stderr and "Audio:" in probe.stderr
    bad = subprocess.run([sys.executable, str(EXAMPLES / "playmail" / "playmail.py"), " ", "-o", str(out)],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "error:" in bad.stderr


def test_helpdesk_rules():
    a = Answers()
    assert a("When are you OPEN on Saturday?").startswith("We are open from nine")
    assert a("Do you deliver to Spain?").startswith("Delivery takes")
    assert a("Can I pay by card?").startswith("You can pay")
    assert a("What is the meaning of life?") == a.fallback


def test_helpdesk_streams_a_talking_answer():
    _espeak()
    p, url = _start(EXAMPLES / "helpdesk" / "helpdesk.py")
    try:
        page = urllib.request.urlopen(url).read().decode()
        assert "helpdesk.js" in page and "askform" in page
        assert b"live.ask" in urllib.request.urlopen(url + "helpdesk.js").read()

        async def ask():
            async with websockets.connect(url.replace("http://", "ws://") + "ws", max_size=None) as ws:
                hello = json.loads(await ws.recv())
                assert hello["ask"]
                await ws.send(json.dumps({"type": "ask", "text": "How long does delivery take?"}))
                got = []
                while True:
                    m = json.loads(await asyncio.wait_for(ws.recv(), 60))
                    got.append(m)
                    if m["type"] == "end":
                        return got

        msgs = asyncio.run(ask())
        said = " ".join(m["text"] for m in msgs if m["type"] == "sentence")
        assert said == Answers()("delivery")
        assert sum(m["type"] == "frame" for m in msgs) > 40 and any(m["type"] == "audio" for m in msgs)
    finally:
        _stop(p)


def test_newsreader_paragraphs():
    assert paragraphs("One.\nstill one.\n\n  \nTwo!\n") == ["One. still one.", "Two!"]
    assert len(paragraphs((EXAMPLES / "newsreader" / "news.txt").read_text())) == 4


def test_newsreader_reads_in_the_browser(tmp_path):
    _espeak()
    from test_web_browser import _binaries

    _binaries()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    text = tmp_path / "news.txt"
    text.write_text("Good evening.\n\nThat was the news!\n")
    p, url = _start(EXAMPLES / "newsreader" / "newsreader.py", text)
    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--autoplay-policy=no-user-gesture-required", "--window-size=400,600"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    try:
        d.get(url + "?size=160&autoplay=1")
        t0 = time.time()
        while time.time() - t0 < 90 and not d.execute_script("return window.mpeg4faLive && mpeg4faLive.finished"):
            time.sleep(0.3)
        live = d.execute_script("return {p: mpeg4faLive.paragraph, f: mpeg4faLive.frames, m: mpeg4faLive.messages,"
                                " e: mpeg4faLive.errors}")
        assert live["p"] == 2 and live["m"]["start"] == 2 and live["m"]["end"] == 2 and live["f"] > 30, live
        assert not live["e"] and not [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
    finally:
        d.quit()
        _stop(p)


@pytest.mark.parametrize("app", ["helpdesk", "newsreader"])
def test_apps_stop_after_duration(app):
    r = subprocess.run([sys.executable, str(EXAMPLES / app / f"{app}.py"), "--port", "0", "--duration", "0.3"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
