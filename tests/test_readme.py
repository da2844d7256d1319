"""The README is current (built from docs/ by `make readme`) and tells users what they were promised."""

import importlib.util
from pathlib import Path

from mpeg4fa.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[1]


def _build() -> str:
    spec = importlib.util.spec_from_file_location("assemble_readme", ROOT / "docs" / "assemble_readme.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.build()


def test_readme_is_built_from_docs():
    assert (ROOT / "README.md").read_text(encoding="utf-8") == _build(), "run `make readme`"


def test_readme_promises():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    head = text[:1500]
    assert "make demo" in head and "make test" in head
    for name in COMMANDS:
        assert f"mpeg4fa {name}" in text, name
    for must in ("points_000", "faces_000", "mesh_names", "SYN001", "STR004", "docs/img/demo_frame.png",
                 "docs/img/sheet.png"):
        assert must in text, must
    assert (ROOT / "docs" / "img" / "demo_frame.png").is_file() and (ROOT / "docs" / "img" / "sheet.png").is_file()
