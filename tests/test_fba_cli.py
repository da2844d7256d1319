"""The FBA bitstream in the CLI (issue 21): recognised by its start code wherever a FAP stream is read;
``fap convert`` both ways; ``info``; ``lipsync -o x.fba``; errors as ``file:@OFFSET: error: ...``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from mpeg4fa.fap import read_fap
from mpeg4fa.fba import read_fba

from test_fba_codec import _example_bits, to_bytes

EXE = str(Path(sys.executable).with_name("mpeg4fa"))


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=120, cwd=cwd)


def ok(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    r = run(*args, cwd=cwd)
    assert r.returncode == 0, r.stderr
    return r


def test_convert_both_ways_and_info(realdata, tmp_path):
    src = realdata / "xface/anger.fap"
    out = tmp_path / "anger.bin"                     # no .fba suffix: --format fba
    r = run("fap", "convert", str(src), str(out), "--format", "fba", "--quant", "2", "--intra-every", "10",
            "--reconstructed", str(tmp_path / "rec.fap"), "-q")
    assert r.returncode == 0, r.stderr
    assert "FBA bitstream, fap_quant 2" in r.stderr and "bit/s" in r.stderr
    rec = read_fap(tmp_path / "rec.fap")
    assert read_fba(out) == rec
    back = tmp_path / "back.fap"
    r = run("fap", "convert", str(out), str(back))   # recognised by its start code, not by its suffix
    assert r.returncode == 0, r.stderr
    assert read_fap(back) == rec
    r = run("info", str(out), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["format"] == "fba" and d["frames"] == 108
    b = d["bitstream"]
    assert b["planes"] == 108 and b["intra_planes"] == 11 and b["fap_quant"] == [2]
    assert b["bytes"] == out.stat().st_size and abs(b["bit_rate_bps"] - 8 * b["bytes"] / 4.32) < 1e-6
    r = run("info", str(out))
    assert "bitstream: 108 planes, 11 intra; fap_quant 2" in r.stdout and "bit/s" in r.stdout


def test_decode_and_validate_accept_bitstreams(realdata, tmp_path):
    fba = tmp_path / "s.fba"
    fba.write_bytes(to_bytes(_example_bits()))
    r = run("decode", str(fba), "-o", str(tmp_path / "a.npz"), "--no-progress", "-q")
    assert r.returncode == 0, r.stderr
    with np.load(tmp_path / "a.npz") as z:
        assert z["frame"].tolist() == [0, 4]
    r = run("decode", str(fba), "-o", str(tmp_path / "a.glb"), "--no-progress", "-q",
            "--alphabet-defaults", "once", "--legacy-start-codes", "refuse")
    assert r.returncode == 0, r.stderr


def test_errors_are_one_positioned_line_and_no_output(tmp_path):
    data = to_bytes(_example_bits())
    cut = tmp_path / "cut.fba"
    cut.write_bytes(data[:14])
    out = tmp_path / "x.fap"
    r = run("fap", "convert", str(cut), str(out))
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"{cut}:@") and ": error: " in lines[0]
    assert not out.exists()
    dct = tmp_path / "dct.fba"
    bits = "".join(f"{b:08b}" for b in data)
    k = 32 + 19 + 5 + 46 + 1                          # coding_type of the first plane
    dct.write_bytes(to_bytes(bits[:k] + "1" + bits[k + 1:]))
    r = run("decode", str(dct), "-o", str(tmp_path / "d.npz"), "--no-progress")
    assert r.returncode == 2 and r.stderr.strip() == (f"{dct}:@12: error: coding_type 1 (DCT segment coding) is "
                                                      f"not supported: its syntax is not public (D15.4)")
    assert not (tmp_path / "d.npz").exists()
    bad = tmp_path / "bad.fba"
    bad.write_bytes(b"\x00\x00\x01\xb6" + data[4:])
    r = run("info", str(bad))
    assert r.returncode == 2 and r.stderr.startswith(f"{bad}:@0: error: bad start code 0x000001B6")


def test_lipsync_writes_fba(realdata, tmp_path):
    out = tmp_path / "pp.fba"
    r = run("lipsync", str(realdata / "speech/purple_plums.json"), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:4] == b"\x00\x00\x01\xba"
    s = read_fba(out)
    assert s.n_frames > 40 and s.mask[:, 2].all()


def test_validate_stream_and_conformance_accept_bitstreams(tmp_path):
    case = Path(__file__).resolve().parent.parent / "conformance" / "cases" / "fba_d15_worked_example"
    r = run("validate", str(case / "scene.wrl"), "--stream", str(case / "stream.fba"), "--json")
    assert r.returncode in (0, 1), r.stderr
    assert "error:" not in r.stderr
    r = run("conformance", "-k", "^fba_")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "20 cases: 20 passed" in r.stdout


def test_say_writes_fba_and_wav(tmp_path):
    out = tmp_path / "hi.fba"
    r = run("say", "Bob, maybe :-) pop music", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "hi.wav").is_file()
    s = read_fba(out)
    assert s.n_frames > 10 and s.mask[:, 1].any()     # the emoticon's FAP 2 expression is coded


def test_every_stream_reader_takes_a_bitstream(tmp_path):
    """retarget, web and batch read FBA bitstreams like .fap files (recognised by the start code)."""
    (tmp_path / "t.txt").write_text("_ 0 0.1\nm 0.1 0.2\nA: 0.2 0.5\np 0.5 0.58\n")
    ok("lipsync", "t.txt", "-o", "s.fba", cwd=tmp_path)
    assert (tmp_path / "s.fba").read_bytes()[:4] == b"\x00\x00\x01\xba"
    ok("retarget", "s.fba", "-o", "s.csv", "--to", "arkit", cwd=tmp_path)
    assert (tmp_path / "s.csv").read_text().startswith("Timecode")
    ok("batch", "convert", "s.fba", "--out", "out", "-q", cwd=tmp_path)
    assert list((tmp_path / "out").glob("s.*"))


def test_batch_retarget_equals_retarget_alone(tmp_path):
    """``mpeg4fa batch retarget`` (the sixth batch task) writes the same bytes as ``mpeg4fa retarget``."""
    (tmp_path / "t.txt").write_text("_ 0 0.1\nm 0.1 0.2\nA: 0.2 0.5\np 0.5 0.58\n")
    ok("lipsync", "t.txt", "-o", "s.fap", cwd=tmp_path)
    ok("retarget", "s.fap", "-o", "alone.json", "--to", "oculus", cwd=tmp_path)
    ok("batch", "retarget", "s.fap", "--out", "out", "--to", "oculus", "-q", cwd=tmp_path)
    assert (tmp_path / "out" / "s.json").read_bytes() == (tmp_path / "alone.json").read_bytes()


def test_cli_default_quant_is_the_writers():
    from mpeg4fa.cli._fba import DEFAULT_QUANT as CLI_DEFAULT
    from mpeg4fa.fba.tables import DEFAULT_QUANT

    assert CLI_DEFAULT == DEFAULT_QUANT == 16
