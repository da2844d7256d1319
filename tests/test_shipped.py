"""The suite tests what users install: the wheel in the virtual environment, not the source tree."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mpeg4fa

ROOT = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).with_name("mpeg4fa")


def test_mpeg4fa_is_the_installed_wheel():
    here = Path(mpeg4fa.__file__).resolve()
    assert "site-packages" in here.parts, here
    assert ROOT / "mpeg4fa" not in here.parents and here.parent != ROOT / "mpeg4fa", here


def test_console_script_is_installed():
    assert CLI.is_file(), CLI
    out = subprocess.run([str(CLI), "--version"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and mpeg4fa.__version__ in out.stdout


def test_wheel_ships_the_conformance_cases_not_the_generator():
    from mpeg4fa import conform

    root = conform.default_root()
    assert "site-packages" in root.parts, root
    cases = conform.find_cases()
    on_disk = sorted(p.name for p in (ROOT / "conformance" / "cases").iterdir() if (p / "case.toml").is_file())
    assert sorted(c.name for c in cases) == on_disk
    installed = Path(mpeg4fa.__file__).resolve().parent
    assert not (installed / "_conformance" / "regen.py").exists()
    assert not (installed / "_conformance" / "cases.py").exists()


def test_conformance_cli_runs_from_the_installed_package(tmp_path):
    out = subprocess.run([str(CLI), "conformance", "-k", "^d01_", "--json"], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    import json

    doc = json.loads(out.stdout)
    assert doc["totals"]["total"] >= 5 and doc["totals"]["pass"] == doc["totals"]["total"]
