"""CLI skeleton: version, help speed, spec lookups, exit codes, the cli.py shim."""

import json
import subprocess
import sys
import time
from pathlib import Path

from mpeg4fa.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_spec_fap_json(capsys):
    assert main(["spec", "fap", "3", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["name"] == "open_jaw" and row["units"] == "MNS" and row["documented_range"] == [0.0, 4320.0]


def test_spec_fp_text(capsys):
    assert main(["spec", "fp", "3.1"]) == 0
    out = capsys.readouterr().out
    assert "feature point 3.1" in out and "fdp_index" in out and "14" in out


def test_bad_fap_exit_2(capsys):
    assert main(["spec", "fap", "99"]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "outside 1..68" in err


def test_usage_error_exit_2(capsys):
    assert main(["no-such-command"]) == 2


def test_version(capsys):
    assert main(["--version"]) == 0
    assert "mpeg4fa" in capsys.readouterr().out


def test_shim_and_help_fast():
    t = time.perf_counter()
    r = subprocess.run([sys.executable, str(ROOT / "cli.py"), "--help"], capture_output=True, text=True)
    elapsed = time.perf_counter() - t
    assert r.returncode == 0 and "decode" in r.stdout
    # heavy libraries are imported lazily (generous bound: includes interpreter start-up)
    r2 = subprocess.run([sys.executable, "-X", "importtime", str(ROOT / "cli.py"), "--help"],
                        capture_output=True, text=True)
    for heavy in ("pyvista", "vtk", "pxr", "trimesh", "igl", "scipy"):
        assert f" {heavy}\n" not in r2.stderr and f" {heavy}." not in r2.stderr, heavy
    assert elapsed < 3.0


def test_shim_same_as_main():
    r = subprocess.run([sys.executable, str(ROOT / "cli.py"), "spec", "fap", "19", "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout)["units"] == "IRISD"
