"""Write the decoder options table (mpeg4fa.options.OPTIONS) into docs/decoder.md between the
``<!-- options-table: start -->`` and ``<!-- options-table: end -->`` markers.

    python tools/options_table.py          # rewrite the table
    python tools/options_table.py --check  # exit 1 when the page's table differs (tests/test_cli_grammar.py)
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "decoder.md"
START, END = "<!-- options-table: start -->\n", "<!-- options-table: end -->"


def render(text: str) -> str:
    from mpeg4fa.options import markdown_table

    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    return head + START + markdown_table() + END + tail


def main(argv: list[str]) -> int:
    text = PAGE.read_text(encoding="utf-8")
    new = render(text)
    if "--check" in argv:
        return 0 if new == text else 1
    if new != text:
        PAGE.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
