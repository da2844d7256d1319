"""``mpeg4fa batch render`` (issue 27): the videos and frames are the bytes ``mpeg4fa render`` writes alone,
and the report page links each rendered video."""

from __future__ import annotations

from pathlib import Path

import pytest

from _support import optional
from batch_corpus import checksums, cli, corpus
from mpeg4fa.batch import read_records
from mpeg4fa.batch.worker import sha256_file


@pytest.fixture(scope="module")
def gl():
    from mpeg4fa.errors import MissingDependencyError
    from mpeg4fa.render import check_gl

    try:
        check_gl()
    except MissingDependencyError as exc:
        optional("egl", str(exc))


def test_batch_render_matches_render_alone(gl, tmp_path):
    src = tmp_path / "in"
    corpus(src, 2, frames=6)
    out = tmp_path / "out"
    r = cli("batch", "render", str(src), "--out", str(out), "--size", "48", "-j", "2", timeout=300)
    assert r.returncode == 0, r.stderr
    sums = checksums(out / "batch-render.jsonl")
    alone = tmp_path / "alone.mp4"
    r = cli("render", str(src / "gen_001.fap"), "-o", str(alone), "--size", "48", "--no-progress", timeout=300)
    assert r.returncode == 0, r.stderr
    assert sha256_file(alone) == sums["gen_001.fap"] == sha256_file(out / "gen_001.mp4")
    rec = read_records(out / "batch-render.jsonl")["gen_000.fap"]
    assert rec["figures"]["video_frames"] == 6 and rec["figures"]["width"] == 48
    page = (out / "report.html").read_text()
    assert '<a href="gen_000.mp4">' in page and '<a href="gen_001.mp4">' in page
    # an odd size is refused before anything runs (H.264), like `mpeg4fa render`
    r = cli("batch", "render", str(src), "--out", str(tmp_path / "odd"), "--size", "47")
    assert r.returncode == 2 and "H.264 needs an even size" in r.stderr
    assert not (tmp_path / "odd").exists()


def test_batch_render_png_frames(gl, tmp_path):
    src = tmp_path / "in"
    corpus(src, 1, frames=4)
    out = tmp_path / "out"
    r = cli("batch", "render", str(src), "--out", str(out), "--size", "40", "--format", "png", "--frame", "2",
            "--serial", timeout=300)
    assert r.returncode == 0, r.stderr
    alone = tmp_path / "alone.png"
    assert cli("render", str(src / "gen_000.fap"), "-o", str(alone), "--size", "40", "--frame", "2").returncode == 0
    assert (out / "gen_000.png").read_bytes() == Path(alone).read_bytes()
