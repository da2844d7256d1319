"""Every CLI failure, through the installed entry point: exit 2 and one line ``PATH[:line:col]: error: ...``
(or ``PATH:@N:`` for a byte offset), no traceback, no partial output (issue: tested as shipped)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

CLI = Path(sys.executable).with_name("mpeg4fa")
# a folder nothing can be created in, even as root: sysfs is mounted read-only for files
UNWRITABLE = Path("/sys")
ONE_LINE = re.compile(r"^(\S[^\n]*?)(:\d+:\d+|:@\d+)?: error: [^\n]+\n?$")


def _mask(*faps: int) -> str:
    bits = ["0"] * 68
    for f in faps:
        bits[f - 1] = "1"
    return " ".join(bits)


# a small face scene: one mesh (a 9 × 9 grid), no tables (simplify keeps what there is)
_GRID = [(x, y, 0.0) for y in range(9) for x in range(9)]
_TRIS = [i for y in range(8) for x in range(8) for i in (y * 9 + x, y * 9 + x + 1, (y + 1) * 9 + x, -1,
                                                          y * 9 + x + 1, (y + 1) * 9 + x + 1, (y + 1) * 9 + x, -1)]
TINY_FACE = ("#VRML V2.0 utf8\nFace { fdp FDP { faceSceneGraph [ Shape { geometry DEF Skin IndexedFaceSet { "
             "coord Coordinate { point [ " + ", ".join(f"{x} {y} {z}" for x, y, z in _GRID) + " ] } "
             "coordIndex [ " + " ".join(map(str, _TRIS)) + " ] } } ] } }\n")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    (d / "s.fap").write_text(f"2.1 demo 25 2\n{_mask(3)}\n0 512\n{_mask(3)}\n1 300\n")
    (d / "empty.fap").write_bytes(b"")
    (d / "empty.wrl").write_bytes(b"")
    (d / "header.wrl").write_text("#VRML V2.0 utf8\n")
    rnd = bytes((i * 97 + 13) % 256 for i in range(400))   # deterministic "random" bytes with NULs
    (d / "bin.fap").write_bytes(rnd)
    (d / "bin.wrl").write_bytes(rnd)
    import gzip

    (d / "s.wrl.gz").write_bytes(gzip.compress((d / "s.fap").read_bytes()))
    (d / "t.txt").write_text("_ 0 0.1\nm 0.1 0.2\nA: 0.2 0.5\n")
    (d / "empty.txt").write_text("")
    (d / "tiny.wrl").write_text(TINY_FACE)
    return d


def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(CLI), *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def assert_one_line_error(r: subprocess.CompletedProcess, path: str | None = None) -> None:
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    first = r.stderr.splitlines()[0] if r.stderr else ""
    assert ONE_LINE.match(first + "\n"), r.stderr
    if path is not None:
        assert first.startswith(path), (path, first)


WRITERS = [
    ("decode", ["decode", "s.fap", "-o", "{out}/o.npz"], "o.npz"),
    ("decode-glb", ["decode", "s.fap", "-o", "{out}/o.glb"], "o.glb"),
    ("render-png", ["render", "s.fap", "-o", "{out}/o.png", "--size", "64"], "o.png"),
    ("sheet", ["sheet", "-o", "{out}/s.png", "--fap", "3", "--cell", "32"], "s.png"),
    ("fap-convert", ["fap", "convert", "s.fap", "{out}/o.fap"], "o.fap"),
    ("lipsync", ["lipsync", "t.txt", "-o", "{out}/o.fap"], "o.fap"),
    ("demo", ["demo", "-o", "{out}/demo", "--no-video"], "demo"),
    ("say", ["say", "Hi there.", "-o", "{out}/x.mp4", "--size", "64"], "x.mp4"),
    ("simplify", ["simplify", "tiny.wrl", "--target", "40", "-o", "{out}/small.wrl"], "small.wrl"),
]


@pytest.mark.parametrize("name,args,target", WRITERS, ids=[w[0] for w in WRITERS])
def test_unwritable_output_is_one_line(files, name, args, target):
    r = run([a.format(out=UNWRITABLE) for a in args], files)
    assert_one_line_error(r, str(UNWRITABLE / target))
    assert not (UNWRITABLE / target).exists()


FILE_WRITERS = [w for w in WRITERS if w[0] != "demo"]      # demo -o makes its output folder (and parents)


@pytest.mark.parametrize("name,args,target", FILE_WRITERS, ids=[w[0] for w in FILE_WRITERS])
def test_missing_output_folder_is_one_line(files, name, args, target):
    r = run([a.format(out="nodir") for a in args], files)
    assert_one_line_error(r, f"nodir/{target}")
    assert not (files / "nodir").exists()


@pytest.mark.parametrize("args,path", [
    (["decode", "missing.fap", "-o", "o.npz"], "missing.fap"),
    (["render", "missing.fap", "-o", "o.png"], "missing.fap"),
    (["lipsync", "missing.txt", "-o", "o.fap"], "missing.txt"),
    (["info", "missing.wrl"], "missing.wrl"),
    (["validate", "missing.wrl"], "missing.wrl"),
    (["decode", "empty.fap", "-o", "o.npz"], "empty.fap:1:1"),
    (["render", "empty.fap", "-o", "o.png"], "empty.fap:1:1"),
    (["info", "empty.fap"], "empty.fap:1:1"),
    (["info", "empty.wrl"], "empty.wrl"),
    (["info", "header.wrl"], "header.wrl"),
    (["lipsync", "empty.txt", "-o", "o.fap"], "empty.txt"),
    (["decode", "bin.fap", "-o", "o.npz"], "bin.fap:@"),
    (["info", "bin.wrl"], "bin.wrl:@"),
    (["decode", "s.wrl.gz", "-o", "o.npz"], "s.wrl.gz:"),        # a scene given as the stream
    (["decode", "s.fap", "-m", "s.fap", "-o", "o.npz"], "s.fap:1:1"),  # a stream given as the model
])
def test_bad_inputs_are_one_line(files, args, path):
    r = run(args, files)
    assert_one_line_error(r, path)
    assert len(r.stderr) < 400, r.stderr           # the bytes of a binary input are never echoed
    for out in ("o.npz", "o.png", "o.fap"):
        assert not (files / out).exists()


def test_gzip_stream_named_not_echoed(files):
    r = run(["decode", "s.wrl.gz", "-o", "o.npz"], files)
    assert "gzip" in r.stderr and "\x1f" not in r.stderr


@pytest.mark.parametrize("args", [
    ["say", "", "-o", "x.fap"], ["say", "   ", "-o", "x.fap"],
    ["say", "hi", "-o", "x.mp4", "--size", "0"], ["say", "hi", "-o", "x.mp4", "--size", "-5"],
    ["say", "hi", "-o", "x.mp4", "--size", "100000"], ["say", "hi", "-o", "x.mp4", "--size", "101"],
    ["decode", "s.fap", "-o", "o.npz", "--no-such-flag"],
])
def test_usage_errors_are_one_line(files, args):
    r = run(args, files)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert re.match(r"^mpeg4fa \w+: error: ", r.stderr), r.stderr
    assert not list(files.glob("x.*"))


def test_plurals(files, tmp_path):
    r = run(["validate", "empty.wrl"], files)
    assert "1 error," in r.stderr + r.stdout and "1 errors" not in r.stderr + r.stdout


def test_read_only_mount_when_possible(files, tmp_path):
    """Where a read-only tmpfs can be mounted (root in a container), the same one line for it."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "ro", "tmpfs", str(ro)],
                                           capture_output=True).returncode != 0:
        pytest.skip("cannot mount a read-only tmpfs here (the /sys cases above cover unwritable folders)")
    try:
        r = run(["decode", "s.fap", "-o", str(ro / "o.npz")], files)
        assert_one_line_error(r, str(ro / "o.npz"))
        assert "Read-only file system" in r.stderr
    finally:
        subprocess.run(["umount", str(ro)], capture_output=True)


# --------------------------------------------------------------------------- integer FAP values by default

_STRICT_INT = re.compile(r"^-?\d+$")


def strict_integer_values(path: Path) -> int:
    """An integer-only .fap reader, written independently of mpeg4fa's: every value token after the frame
    number must be an integer.  Returns the number of value tokens checked."""
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    n = 0
    for i in range(1, len(lines) - 1, 2):
        mask, values = lines[i].split(), lines[i + 1].split()
        assert len(mask) == 68 and set(mask) <= {"0", "1"}, lines[i]
        for tok in values:
            assert _STRICT_INT.match(tok), (path, i + 2, tok)
            n += 1
    return n


def test_lipsync_writes_integers_by_default(files, tmp_path):
    out = tmp_path / "o.fap"
    r = run(["lipsync", "t.txt", "-o", str(out)], files)
    assert r.returncode == 0, r.stderr
    assert strict_integer_values(out) > 20


def test_lipsync_decimals_keeps_fractions(files, tmp_path):
    out = tmp_path / "o.fap"
    r = run(["lipsync", "t.txt", "-o", str(out), "--decimals", "exact"], files)
    assert r.returncode == 0, r.stderr
    assert any("." in tok for ln in out.read_text().splitlines()[2::2] for tok in ln.split())
    r = run(["lipsync", "t.txt", "-o", str(out), "--decimals", "9"], files)
    assert r.returncode == 2 and "--decimals" in r.stderr


def test_say_and_demo_write_integers(files, tmp_path):
    out = tmp_path / "s.fap"
    r = run(["say", "Hello, bob.", "-o", str(out)], files)
    if r.returncode != 0 and "espeak" in r.stderr:
        from _support import optional

        optional("espeak", r.stderr.strip())
    assert r.returncode == 0, r.stderr
    assert strict_integer_values(out) > 20
    r = run(["demo", "-o", str(tmp_path / "demo"), "--no-video"], files)
    assert r.returncode == 0, r.stderr
    assert strict_integer_values(tmp_path / "demo" / "demo.fap") > 20
