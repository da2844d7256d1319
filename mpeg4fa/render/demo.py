"""The README's picture: the default face saying "aa" with a light smile, front view, anti-aliased.

``python -m mpeg4fa.render.demo [PATH]`` (default ``docs/img/demo_frame.png``) or
:func:`write_demo_frame`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: the demo frame: viseme 10 "aa" at blend 40 (D5: P = 40) with expression 1 joy at intensity 30.
DEMO_VISEME = (10, 0, 40, 0)
DEMO_EXPRESSION = (1, 30, 0, 0, 0, 0)


def demo_stream():
    """A one-frame FapStream: an open "aa" mouth with a light smile (FAP 1 and FAP 2)."""
    from ..fap.stream import FapStream

    st = FapStream.empty(1, fps=25.0, name="mpeg4fa demo frame")
    st.mask[0, :2] = True
    st.viseme[0] = DEMO_VISEME
    st.expression[0] = DEMO_EXPRESSION
    return st


def write_demo_frame(path: str | os.PathLike = "docs/img/demo_frame.png", *, model=None, size: int = 512,
                     view: str = "front") -> Path:
    """Render the demo frame of ``model`` (default: the default face) to a PNG (folder created); returns
    the path.  About 0.1 MB at 512²."""
    import mpeg4fa

    from .video import render_png

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    face = mpeg4fa.load_model(None) if model is None else model
    anim = mpeg4fa.decode(face, demo_stream(), exact=False)
    render_png(anim, p, 0, size=size, view=view, aa=True)
    return p


if __name__ == "__main__":  # pragma: no cover
    write_demo_frame(*(sys.argv[1:2] or []))
