"""Shared test fixtures: the ../shared/realdata folder (skipped with a reason when absent, a failure under
MPEG4FA_REQUIRE) and headless VTK."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
# the backend calibration (mpeg4fa.animate.calibrate) of this test session goes to a folder of its own, not the
# user's cache (the CLI tests' subprocesses inherit it)
if "MPEG4FA_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["MPEG4FA_CACHE_DIR"] = tempfile.mkdtemp(prefix="mpeg4fa-test-cache-")

ROOT = Path(__file__).resolve().parents[1]
REALDATA = ROOT.parent / "shared" / "realdata"

# The tests import mpeg4fa from the installed wheel (make test runs `python -P`, so the checkout is not on
# sys.path); the checkout is appended (after site-packages) only so that the conformance *generator*
# (conformance/*.py, which the wheel does not ship) can be imported by the tests that check it.
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))


@pytest.fixture(scope="session")
def realdata() -> Path:
    """Path of ../shared/realdata; tests using it skip when this checkout has no shared/ beside it (a failure
    under MPEG4FA_REQUIRE=all or =realdata, as in CI)."""
    if not REALDATA.is_dir():
        from _support import optional

        optional("realdata", f"real data folder {REALDATA} is absent")
    return REALDATA
