"""Lint is part of `make test`: ruff over the library (pyflakes, pycodestyle errors, and no print() in the
library: only the CLI prints, through click) and mypy over the library (its type hints are checked, with the
configuration in pyproject.toml)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_clean():
    ruff = Path(sys.executable).with_name("ruff")
    r = subprocess.run([str(ruff), "check", "--output-format", "concise", "mpeg4fa"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_library_never_prints(tmp_path):
    """The T20 rule is really applied: a print() in a library module is reported."""
    ruff = Path(sys.executable).with_name("ruff")
    bad = tmp_path / "mpeg4fa" / "noisy.py"
    bad.parent.mkdir()
    bad.write_text("def f():\n    print('hi')\n")
    r = subprocess.run([str(ruff), "check", "--config", str(ROOT / "pyproject.toml"), "--output-format",
                        "concise", str(bad)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "T201" in r.stdout, r.stdout + r.stderr


def test_mypy_clean(tmp_path):
    """The library's annotations hold: mypy (configured in pyproject.toml) reports no error."""
    r = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy-cache"), "mpeg4fa"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:]
