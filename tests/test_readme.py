"""The README is the front door: short, the two commands first, every command in its tour, the pictures, and
links to the documentation chapters that exist."""

import re
from pathlib import Path

from mpeg4fa.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_is_short_and_starts_with_the_two_commands():
    assert len(README.splitlines()) <= 300
    head = README[:2500]
    assert "make demo" in head and "make test" in head


def test_readme_names_every_command_and_shows_the_pictures():
    for name in COMMANDS:
        assert f"mpeg4fa {name}" in README, name
    for img in ("docs/img/demo_frame.png", "docs/img/sheet.png"):
        assert img in README and (ROOT / img).is_file(), img


def test_readme_links_point_to_files():
    links = re.findall(r"\]\(([^)#]+)\)", README)
    assert links
    for link in links:
        if not link.startswith("http"):
            assert (ROOT / link).is_file(), link


def test_every_docs_chapter_is_in_the_site_navigation():
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    for md in sorted((ROOT / "docs").glob("*.md")):
        assert f": {md.name}" in nav, f"{md.name} is not in mkdocs.yml's nav"
