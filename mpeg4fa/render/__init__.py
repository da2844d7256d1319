"""Headless rendering of face animations: PNG frames, H.264 MP4 with audio, side-by-side comparisons and
the FAP contact sheet (pyvista/VTK off-screen on EGL, OSMesa fallback).

Public API (imported lazily, so ``import mpeg4fa.render`` does not load VTK)::

    Renderer(animation, size=512, view="front", aa=False)   .frame(t) / .frame_index(i) -> (H, W, 3) uint8
    render_png(animation, path, frame=0, ...)
    render_video(animation, path, *, audio=None, size=512, view="front", fps=None, progress=None)
    render_compare([anim_a, anim_b], labels, path, ...)
    contact_sheet(model, path, ...)
    check_gl()            raises MissingDependencyError naming the packages to install
    probe_media(path)     frame count, size, fps and audio duration of a video (bundled ffmpeg)
    write_demo_frame(path="docs/img/demo_frame.png")
"""

from __future__ import annotations

from .gl import APT_PACKAGES, check_gl

__all__ = ["Renderer", "render_png", "render_video", "render_compare", "contact_sheet", "check_gl",
           "probe_media", "write_demo_frame", "sheet_extremes", "APT_PACKAGES"]

_LAZY = {
    "Renderer": "renderer", "render_png": "video", "render_video": "video", "render_compare": "video",
    "probe_media": "video", "contact_sheet": "sheet", "sheet_extremes": "sheet", "write_demo_frame": "demo",
}


def __getattr__(name: str):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'mpeg4fa.render' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{mod}", __name__), name)
