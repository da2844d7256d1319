"""Helpers shared by the tests (imported as ``from _support import optional``).

``optional(tool, reason)`` skips a test whose *optional* tool is missing — unless ``MPEG4FA_REQUIRE`` names
that tool (or is ``all``), in which case the missing tool is a failure.  CI sets ``MPEG4FA_REQUIRE=all`` so
that a broken install never turns into silent skips.  Required dependencies (numpy, scipy, trimesh, igl, pxr,
...) are imported directly and never skipped for.

Tool names: kernel, egl, espeak, gltf-validator, realdata, browser, and any a test adds (documented in
docs/testing.md).
"""

from __future__ import annotations

import os

import pytest

TOOLS = ("kernel", "egl", "espeak", "gltf-validator", "realdata", "browser", "ffmpeg", "dask", "node")


def required(tool: str) -> bool:
    """True when ``MPEG4FA_REQUIRE`` (``all`` or a comma-separated list) names ``tool``."""
    value = os.environ.get("MPEG4FA_REQUIRE", "")
    names = {v.strip() for v in value.split(",") if v.strip()}
    if tool == "kernel" and os.environ.get("MPEG4FA_REQUIRE_KERNEL") == "1":
        return True
    return "all" in names or tool in names


def optional(tool: str, reason: str, *, allow_module_level: bool = False) -> None:
    """Skip for a missing optional ``tool`` (with ``reason``), or fail when MPEG4FA_REQUIRE names it."""
    if required(tool):
        pytest.fail(f"required tool '{tool}' is missing (MPEG4FA_REQUIRE): {reason}", pytrace=False)
    pytest.skip(f"{tool}: {reason}", allow_module_level=allow_module_level)
