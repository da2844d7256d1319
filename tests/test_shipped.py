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
    from mpeg4fa import conformance

    root = conformance.default_root()
    assert "site-packages" in root.parts, root
    cases = conformance.find_cases()
    on_disk = sorted(p.name for p in (ROOT / "conformance" / "cases").iterdir() if (p / "case.toml").is_file())
    assert sorted(c.name for c in cases) == on_disk


def test_wheel_files_hold_the_runner_and_cases_but_no_generator():
    """The installed wheel's own file list (its RECORD): the runner package and every case file, and none of
    the checkout's generator modules (conformance/*.py) anywhere in it."""
    from importlib.metadata import distribution

    files = {f.as_posix() for f in distribution("mpeg4fa").files}
    assert {"mpeg4fa/conformance/__init__.py", "mpeg4fa/conformance/runner.py"} <= files
    cases = ROOT / "conformance" / "cases"
    want = {"mpeg4fa/conformance/cases/" + p.relative_to(cases).as_posix() for p in cases.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}
    assert len(want) > 100 and want <= files, sorted(want - files)[:5]
    shipped = {f for f in files if f.startswith("mpeg4fa/conformance/")}
    assert not [f for f in shipped if f.startswith("mpeg4fa/conformance/cases/") and f.endswith(".py")]
    generator = {p.name for p in (ROOT / "conformance").glob("*.py")} - {"__init__.py"}
    assert {"regen.py", "cases.py"} <= generator
    assert not [f for f in files if f.rsplit("/", 1)[-1] in generator and "conformance" in f], generator
    assert "mpeg4fa/conform.py" not in files                       # the runner moved into the package


def test_conformance_cli_runs_from_the_installed_package(tmp_path):
    out = subprocess.run([str(CLI), "conformance", "-k", "^d01_", "--json"], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    import json

    doc = json.loads(out.stdout)
    assert doc["totals"]["total"] >= 5 and doc["totals"]["pass"] == doc["totals"]["total"]
