"""Build README.md from docs/README.head.md and the per-area docs (``make readme``).

Each area document's headings are demoted one level under a "Reference" chapter, in pipeline order, so the
README holds everything users were promised (NPZ layout, finding codes, audio playback, conformance
coverage...) while each area keeps its own source file.  tests/test_readme.py checks the README is current.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ORDER = ["scene", "fap", "decoder", "export", "model", "render", "validate", "speech", "importers",
         "conformance"]


def demote(text: str) -> str:
    out, fence = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            fence = not fence
        if not fence and re.match(r"#{1,5} ", line):
            line = "#" + line
        out.append(line)
    return "\n".join(out).strip() + "\n"


def build() -> str:
    parts = [(DOCS / "README.head.md").read_text(encoding="utf-8").rstrip() + "\n", "\n# Reference\n"]
    for name in ORDER:
        p = DOCS / f"{name}.md"
        if p.is_file():
            parts.append("\n" + demote(p.read_text(encoding="utf-8")))
    return "".join(parts)


if __name__ == "__main__":
    target = DOCS.parent / "README.md"
    text = build()
    if "--check" in sys.argv:
        sys.exit(0 if target.read_text(encoding="utf-8") == text else 1)
    target.write_text(text, encoding="utf-8")
