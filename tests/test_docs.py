"""The documentation is true: the site builds with ``mkdocs build --strict`` and every ``bash``/``python`` block
of the README and of docs/ runs, as written, in a scratch folder holding the files the examples name (made by
mpeg4fa, or copied from ../shared/realdata at test time).

A block preceded by ``<!-- not run: REASON -->`` is shown but not run (the two make commands, which run this
suite; system package installs).  Python blocks of one page share one namespace, in page order, after the
page's setup below (the variables a reference page assumes, e.g. an ``anim`` to export).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
BLOCK = re.compile(r"^(?:<!-- not run: (?P<why>[^>]*) -->\n)?```(?P<lang>bash|sh|python)\n(?P<body>.*?)^```",
                   re.S | re.M)

#: Python run before a page's blocks (names the page's snippets take as given).
SETUP = {
    "export.md": "import mpeg4fa\nmodel = mpeg4fa.load_model()\nstream = mpeg4fa.read_fap('talk.fap')\n",
    "model.md": ("import numpy as np, trimesh\nm = trimesh.load('head.obj', process=False)\n"
                 "V, F = np.asarray(m.vertices), np.asarray(m.faces)\n"
                 "import json\npoints = np.array(json.load(open('head_fp.json'))['points'])\n"),
    "render.md": "import mpeg4fa\nanim2 = mpeg4fa.decode(mpeg4fa.load_model(), mpeg4fa.read_fap('talk.fap'), exact=False)\n",
    "speech.md": ("import numpy as np, mpeg4fa\nmodel = mpeg4fa.load_model()\ntimes = np.arange(0, 1, 0.04)\n"),
    "scene.md": "text = open('face.wrl').read()\n",
    "conformance.md": ("import numpy as np\nexpected_arrays = {'frame': np.zeros(1, np.int64)}\n"
                       "actual_arrays = dict(expected_arrays)\ntol = 1e-4\n"),
}


def blocks(page: Path) -> list[tuple[int, str, str, str | None]]:
    text = page.read_text(encoding="utf-8")
    return [(text[:m.start()].count("\n") + 1, m.group("lang"), m.group("body"), m.group("why"))
            for m in BLOCK.finditer(text)]


PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))


@pytest.fixture(scope="module")
def scratch(tmp_path_factory, realdata):
    """The files the examples name, made by mpeg4fa (or copied from realdata for this run only)."""
    d = tmp_path_factory.mktemp("docs")
    env = os.environ | {"PATH": f"{BIN}:{os.environ.get('PATH', '')}"}

    def sh(cmd: str) -> None:
        subprocess.run(cmd, shell=True, check=True, cwd=d, env=env, capture_output=True, timeout=300)

    import numpy as np

    from mpeg4fa import scene
    from mpeg4fa._data import data_path

    src = data_path("models") / "default_face.wrl.gz"
    s = scene.load(src)
    for name in ("face.wrl", "face.bt", "face.wrl.gz", "small_src.wrl"):
        scene.save(s, d / name)
    (d / "scene.txt").write_text((d / "face.bt").read_text())
    (d / "talk.txt").write_text("_ 0 0.1\nm 0.1 0.2\nA: 0.2 0.45\np 0.45 0.55\nA: 0.55 0.8\n_ 0.8 1.0\n")
    sh("mpeg4fa lipsync talk.txt -o talk.fap")
    shutil.copy(realdata / "speech" / "hello_welcome.json", d / "TIMINGS")   # espeak-ng phoneme events
    sh("mpeg4fa lipsync TIMINGS -o speech.fap")       # the speech of speech.wav, about 2 s
    for name in ("a.fap", "b.fap", "out.fap", "walk.fap", "long.fap", "huge.fap"):
        shutil.copy(d / "talk.fap", d / name)
    shutil.copy(realdata / "speech" / "hello_welcome.wav", d / "speech.wav")
    shutil.copy(realdata / "speech" / "hello_welcome.json", d / "hello.json")
    shutil.copy(realdata / "xface" / "anger.fap", d / "anger.fap")
    shutil.copy(realdata / "xface" / "alice.fdp", d / "alice.fdp")
    shutil.copy(realdata / "candide" / "candide3_stripped.wfm", d / "candide3.wfm")
    shutil.copy(realdata / "mediapipe" / "canonical_face_model.obj", d / "face.obj")
    # the rig bridges' inputs (made by mpeg4fa from the same stream), a small corpus, bitstreams, a personality
    shutil.copy(d / "talk.fap", d / "s.fap")
    sh("mpeg4fa retarget s.fap -o capture.csv --to arkit && mpeg4fa retarget s.fap -o azure.json --to oculus"
       " && mpeg4fa retarget s.fap -o cues.tsv --to rhubarb && mpeg4fa decode s.fap -o avatar.glb --rig arkit")
    (d / "corpus" / "speech").mkdir(parents=True)
    shutil.copy(d / "talk.fap", d / "corpus" / "talk.fap")
    shutil.copy(realdata / "xface" / "joy.fap", d / "corpus" / "joy.fap")
    shutil.copy(realdata / "speech" / "hello_welcome.json", d / "corpus" / "speech" / "hello.json")
    sh("mpeg4fa lipsync corpus/speech/hello.json -o corpus/speech/hello.fap")
    (d / "list.csv").write_text("path\ncorpus/talk.fap\ncorpus/joy.fap\n")
    sh("mpeg4fa fap convert talk.fap talk.fba && cp talk.fba long.fba")
    from mpeg4fa._data import data_path as _dp

    shutil.copy(_dp("facedefs") / "prosody" / "calm.toml", d / "my.toml")
    # a mesh with feature points for `author`: the MediaPipe mesh with the 84 points its importer estimates
    import json

    from mpeg4fa import spec
    from mpeg4fa.importers.landmarks import landmark_points, load_mesh

    shutil.copy(d / "face.obj", d / "head.obj")
    V, F = load_mesh(d / "head.obj")
    pts, _ = landmark_points(V, F, "mediapipe")
    assert np.isfinite(pts).all() and len(pts) == len(spec.feature_points())
    json.dump({"points": pts.tolist()}, open(d / "head_fp.json", "w"))
    return d, env


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_code_blocks_run(page, scratch):
    d, env = scratch
    ns: dict = {"__name__": "__docs__"}
    cwd = os.getcwd()
    os.chdir(d)
    try:
        if page.name in SETUP:
            exec(SETUP[page.name], ns)
        ran = 0
        for line, lang, body, why in blocks(page):
            if why is not None:
                continue
            if lang == "python":
                try:
                    exec(compile(body, f"{page.name}:{line}", "exec"), ns)
                except Exception as exc:  # noqa: BLE001 - report which block failed, with its line
                    pytest.fail(f"{page.name}:{line}: python block failed: {type(exc).__name__}: {exc}")
            else:
                r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", body], cwd=d, env=env,
                                   capture_output=True, text=True, timeout=600)
                assert r.returncode == 0, f"{page.name}:{line}: shell block failed:\n{r.stdout}\n{r.stderr}"
            ran += 1
    finally:
        os.chdir(cwd)


def test_site_builds_strict(tmp_path):
    r = subprocess.run([str(BIN / "mkdocs"), "build", "--strict", "-d", str(tmp_path / "site")], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, env=os.environ | {"NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "site" / "index.html").is_file()
    assert (tmp_path / "site" / "decoder" / "index.html").is_file()
