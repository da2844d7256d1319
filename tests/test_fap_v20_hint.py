"""D14 / VREng: a version-2.0 stream with values far beyond hand-made ones names --v20-divisor 20, on every
command that reads streams; other streams get no such hint."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mpeg4fa.fap import iter_fap, read_fap

CLI = Path(sys.executable).with_name("mpeg4fa")


def _stream(version: str, value: int, frames: int = 20) -> str:
    mask = " ".join("1" if i == 2 else "0" for i in range(68))       # FAP 3 (open_jaw: documented 0..4320)
    recs = "".join(f"{mask}\n{t} {value}\n" for t in range(frames))
    return f"{version} big 25 {frames}\n{recs}"


def hints(stream) -> list:
    return [w for w in stream.warnings if w.code == "FAP-V20"]


@pytest.mark.parametrize("version,value,expected", [
    ("2.0", 3000, True),      # ≥ half of 4320 in every record
    ("2.0", 1000, False),     # an ordinary open jaw
    ("2.1", 3000, False),     # only version 2.0 files follow VREng's convention
])
def test_hint_only_for_large_v20_values(tmp_path, version, value, expected):
    p = tmp_path / "s.fap"
    p.write_text(_stream(version, value))
    assert bool(hints(read_fap(p))) is expected
    chunks = list(iter_fap(p, chunk=4))
    assert sum(len(hints(c)) for c in chunks) == (1 if expected else 0)    # once per stream, not per chunk
    assert not hints(read_fap(p, v20_divisor=20))


def test_hint_on_the_real_vreng_stream(realdata):
    s = read_fap(realdata / "vreng" / "jag.fap")
    (h,) = hints(s)
    assert "--v20-divisor 20" in h.message and h.line == 1


@pytest.mark.parametrize("args", [["info", "{p}"], ["decode", "{p}", "-o", "{out}/o.npz", "--no-exact"],
                                  ["render", "{p}", "-o", "{out}/o.png", "--size", "48"],
                                  ["fap", "convert", "{p}", "{out}/o.fap"]])
def test_every_stream_command_prints_the_hint(tmp_path, args):
    p = tmp_path / "s.fap"
    p.write_text(_stream("2.0", 3000))
    r = subprocess.run([str(CLI), *[a.format(p=p, out=tmp_path) for a in args]], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "--v20-divisor 20" in r.stdout + r.stderr


def test_info_streams_a_300k_frame_file_in_bounded_memory(tmp_path):
    """``info`` on a 300,000-frame stream (≈ 80 MB) peaks below 200 MB RSS (it reads the file in chunks)."""
    T = 300_000
    mask = " ".join("1" if 2 <= i < 28 else "0" for i in range(68))      # 26 lip/jaw FAPs
    vals = " ".join(str((k * 37) % 400 - 200) for k in range(26))
    p = tmp_path / "big.fap"
    with open(p, "w") as f:
        f.write(f"2.1 big 25 {T}\n")
        f.write("".join(f"{mask}\n{i} {vals}\n" for i in range(T)))
    assert p.stat().st_size > 70e6
    probe = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
             "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); "
             "print(r.stdout[:2000])")
    r = subprocess.run([sys.executable, "-c", probe, str(CLI), "info", str(p), "--json"], capture_output=True,
                       text=True, timeout=300)
    rc, kb = map(int, r.stdout.split("\n")[0].split())
    assert rc == 0, r.stdout
    assert kb < 200 * 1024, f"info peaked at {kb / 1024:.0f} MB RSS"
    assert f'"frames": {T}' in r.stdout
