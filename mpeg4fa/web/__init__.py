"""The face in a web page: a static three.js player locked to the audio clock, with the GLB in a web profile
(at most N morph targets per mesh).  See docs/web.md.

Public API::

    web_profile(animation, max_targets=64, basis="stream", normals=False) -> WebProfile
    write_site(animation, out_dir, stream=..., audio=..., max_targets=64, ...) -> SiteReport
    serve(folder, port=0) -> SiteServer            (HTTP on 127.0.0.1, with byte ranges for audio seeking)
"""

from __future__ import annotations

from .profile import DEFAULT_MAX_TARGETS, ERROR_GOAL_MM, CoordProfile, WebProfile, web_profile
from .server import SiteServer, serve
from .site import SiteReport, fap_curves, three_version, vendor_dir, write_site

__all__ = ["DEFAULT_MAX_TARGETS", "ERROR_GOAL_MM", "CoordProfile", "WebProfile", "web_profile", "SiteServer",
           "serve", "SiteReport", "fap_curves", "three_version", "vendor_dir", "write_site"]
