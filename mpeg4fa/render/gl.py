"""Headless OpenGL: choose EGL (VTK falls back to OSMesa), check that a context can be made, import pyvista.

VTK ≥ 9.4 wheels pick X, EGL or OSMesa at run time; without ``VTK_DEFAULT_OPENGL_WINDOW`` VTK tries X first
(a warning and a slow first frame), so the library asks for EGL unless the user chose otherwise.
"""

from __future__ import annotations

import os
import subprocess
import sys

from ..errors import MissingDependencyError

#: Debian/Ubuntu packages that provide a headless OpenGL context for VTK.
APT_PACKAGES = ("libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libosmesa6")

INSTALL_HINT = ("install the system OpenGL libraries: apt-get install -y --no-install-recommends "
                + " ".join(APT_PACKAGES) + " (and set VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow)")

PIP_HINT = "install the rendering extra: pip install 'mpeg4fa[render]' (pyvista, vtk, imageio, imageio-ffmpeg)"

#: Run in a child process: a missing libOSMesa makes VTK abort or segfault, which must not kill the caller.
_PROBE_SNIPPET = (
    "from vtkmodules.vtkRenderingOpenGL2 import vtkOpenGLRenderWindow\n"
    "from vtkmodules.vtkRenderingCore import vtkRenderWindow\n"
    "w = vtkRenderWindow()\n"
    "w.SetOffScreenRendering(1)\n"
    "w.SetSize(8, 8)\n"
    "ok = w.SupportsOpenGL()\n"
    "print('MPEG4FA_GL', int(bool(ok)), w.GetClassName())\n"
)

_checked: bool = False


def set_headless_default() -> None:
    """Ask VTK for an EGL off-screen window unless ``VTK_DEFAULT_OPENGL_WINDOW`` is already set."""
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def _probe_context(timeout: float = 60.0) -> str | None:
    """Try to make an off-screen OpenGL context in a child process; None on success, else why not."""
    set_headless_default()
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE_SNIPPET], capture_output=True, text=True,
                              timeout=timeout, env=os.environ.copy())
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"the OpenGL probe could not run: {exc}"
    for line in proc.stdout.splitlines():
        if line.startswith("MPEG4FA_GL "):
            parts = line.split()
            if parts[1] == "1":
                return None
            return f"{parts[2] if len(parts) > 2 else 'VTK'} reports no usable OpenGL"
    tail = (proc.stderr.strip().splitlines() or [""])[-1][:200]
    how = f"exit status {proc.returncode}" if proc.returncode >= 0 else f"signal {-proc.returncode}"
    return f"VTK could not create an OpenGL context ({how}{': ' + tail if tail else ''})"


def check_gl(force: bool = False) -> None:
    """Raise :class:`MissingDependencyError` unless pyvista/VTK import and an off-screen OpenGL context can
    be made; the message names the pip extra or the apt packages to install.  The result is cached (pass
    ``force=True`` to probe again)."""
    global _checked
    if _checked and not force:
        return
    try:
        import pyvista  # noqa: F401
        import vtkmodules  # noqa: F401
    except ImportError as exc:
        raise MissingDependencyError(f"rendering needs pyvista and vtk ({exc}); {PIP_HINT}") from None
    why = _probe_context()
    if why is not None:
        raise MissingDependencyError(f"no OpenGL context can be made: {why}; {INSTALL_HINT}")
    _checked = True


def import_pyvista():
    """Import and return pyvista for headless use (EGL default set first); a clear error when missing."""
    set_headless_default()
    try:
        import pyvista as pv
    except ImportError as exc:
        raise MissingDependencyError(f"rendering needs pyvista and vtk ({exc}); {PIP_HINT}") from None
    return pv


def import_pil():
    """Import PIL (Pillow, installed with imageio) for text labels; a clear error when missing."""
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError as exc:
        raise MissingDependencyError(f"labels need Pillow ({exc}); {PIP_HINT}") from None
    return Image, ImageDraw, ImageFont
