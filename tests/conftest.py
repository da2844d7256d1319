"""Shared test fixtures: the ../shared/realdata folder (skipped with a reason when absent) and headless VTK."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

ROOT = Path(__file__).resolve().parents[1]
REALDATA = ROOT.parent / "shared" / "realdata"


@pytest.fixture(scope="session")
def realdata() -> Path:
    """Path of ../shared/realdata; tests using it skip when this checkout has no shared/ beside it."""
    if not REALDATA.is_dir():
        pytest.skip(f"real data folder {REALDATA} is absent (outside this repository's CI)")
    return REALDATA
