"""A self-contained static web page that plays a decoded animation with its sound (three.js).

Files written into the output folder (atomically: all or nothing, :func:`mpeg4fa._io.atomic_dir`):

* ``index.html``: the page (classic scripts only, so that it runs from ``file://``, where Chromium refuses
  module scripts and ``fetch``);
* ``face.glb``: the GLB in the web profile (:mod:`.profile`), for other viewers and downloads;
* ``face-data.js``: the same GLB in base64 with the player's data (fps, camera, FAP curves, profile figures)
  as ``window.MPEG4FA_PLAYER``;
* ``audio.wav`` (when given): the sound; the animation's time is the audio element's ``currentTime``;
* ``player.js``, ``player.css``: the player; ``three.bundle.js`` + ``LICENSE-three.txt``: three.js, pinned in
  ``tools/web/package-lock.json`` and bundled into the package at build time (nothing is fetched at view time).
"""

from __future__ import annotations

import base64
import html
import json
import shutil
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_dir
from ..errors import ExportError, MissingDependencyError
from .profile import DEFAULT_MAX_TARGETS, WebProfile, web_profile

#: the player's own files (package data of mpeg4fa.web) and the vendored three.js (mpeg4fa.web._vendor).
PLAYER_FILES = ("player.js", "player.css")
VENDOR_FILES = ("three.bundle.js", "LICENSE-three.txt")
#: most FAP curves drawn in the panel (the ones with the largest range).
MAX_CURVES = 10


@dataclass
class SiteReport:
    """What :func:`write_site` wrote: ``files`` {name: bytes}, the web ``profile``, the GLB's size in the web
    profile and (when measured) in the exact form, build seconds, the three.js version."""

    folder: Path
    files: dict[str, int]
    profile: WebProfile | None           # None: a GLB played as given (or a rig's), no web profile
    glb_bytes: int
    exact_glb_bytes: int | None
    seconds: float
    three_version: str
    unit_mm: float
    audio_seconds: float | None = None
    notes: list[str] = field(default_factory=list)
    summary: dict[str, Any] | None = None     # what a GLB page reports instead of a profile (web.glbsite)

    def as_dict(self) -> dict[str, Any]:
        return {"folder": str(self.folder), "files": self.files, "glb_bytes": self.glb_bytes,
                "audio_seconds": self.audio_seconds,
                "exact_glb_bytes": self.exact_glb_bytes, "seconds": self.seconds, "three": self.three_version,
                "profile": self.profile.as_dict(self.unit_mm) if self.profile is not None else None,
                "notes": self.notes}


def vendor_dir() -> Path:
    """The folder holding the bundled three.js; raises MissingDependencyError when this build has none."""
    folder = Path(str(resources.files("mpeg4fa.web") / "_vendor"))
    if not all((folder / f).is_file() for f in VENDOR_FILES):
        raise MissingDependencyError("this mpeg4fa build has no bundled three.js (built without npm): "
                                     "cd tools/web && npm ci && npm run build, then reinstall")
    return folder


def three_version() -> str:
    """The bundled three.js version (from ``_vendor/vendor.json``)."""
    try:
        return json.loads((vendor_dir() / "vendor.json").read_text())["three"]
    except (OSError, ValueError, KeyError):
        return "unknown"


def fap_curves(stream: Any, limit: int = MAX_CURVES) -> dict[str, Any]:
    """The FAP curves of the panel: the transmitted low-level FAPs with the largest range of values, plus the
    viseme blend and expression intensities when transmitted.  Values are divided by each curve's largest
    |value| (the scale is kept), so they lie in [−1, 1]; (T,) float each, rounded to 3 decimals."""
    if stream is None:
        return {"names": [], "scale": [], "values": []}
    vals = np.asarray(stream.values, np.float64)                  # (T, 68), column i = FAP i + 1
    mask = np.asarray(stream.mask, bool)
    from .. import spec

    rows: list[tuple[float, str, np.ndarray]] = []
    if mask[:, 0].any():
        rows.append((np.inf, "viseme blend", np.asarray(stream.viseme, np.float64)[:, 2]))
    if mask[:, 1].any():
        ex = np.asarray(stream.expression, np.float64)
        rows.append((np.inf, "expression 1", ex[:, 1]))
        if ex[:, 3].any():
            rows.append((np.inf, "expression 2", ex[:, 3]))
    for col in range(2, vals.shape[1]):
        if mask[:, col].any():
            v = vals[:, col]
            span = float(v.max() - v.min())
            if span > 0:
                rows.append((span, f"{col + 1} {spec.FAP_NAMES[col + 1]}", v))
    rows.sort(key=lambda r: -r[0])
    rows = rows[:limit]
    scale = [float(np.abs(r[2]).max()) or 1.0 for r in rows]
    return {"names": [r[1] for r in rows], "scale": scale,
            "values": [np.round(r[2] / s, 3).tolist() for r, s in zip(rows, scale)]}


def player_camera(animation: Any, meters_per_unit: float, aspect: float = 1.0) -> dict[str, Any]:
    """The player's initial camera: the front view mpeg4fa's renderer frames (``mpeg4fa.render.camera``),
    in glTF metres (model units × ``meters_per_unit``)."""
    from ..render.camera import frame_camera

    fp = animation.feature_points
    if fp is not None and np.isfinite(fp).all(axis=1).sum() >= 3:
        cam = frame_camera(fp, fp, "front", aspect)
    else:
        cam = frame_camera(np.concatenate([m.points[0] for m in animation.meshes]), fp, "front", aspect)
    s = float(meters_per_unit)
    return {"position": (cam.position * s).tolist(), "target": (cam.focal_point * s).tolist(),
            "up": cam.view_up.tolist(), "fov": cam.view_angle}


def _page(title: str) -> str:
    t = html.escape(title)
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{t}</title>
<link rel="icon" href="data:,">
<link rel="stylesheet" href="player.css">
</head>
<body>
<main id="app">
  <div id="view"><canvas id="face" aria-label="face animation"></canvas></div>
  <div id="controls">
    <button id="play" type="button" aria-label="play">&#9654;</button>
    <input id="scrub" type="range" min="0" max="1" step="0.001" value="0" aria-label="time">
    <span id="clock">0.00 / 0.00 s</span>
  </div>
  <canvas id="curves" aria-label="FAP curves"></canvas>
  <p id="info"></p>
</main>
<script src="three.bundle.js"></script>
<script src="face-data.js"></script>
<script src="player.js"></script>
</body>
</html>
"""


def write_site(animation: Any, out_dir: str | Path, *, stream: Any = None, audio: str | Path | None = None,
               max_targets: int = DEFAULT_MAX_TARGETS, basis: str = "stream", normals: bool = False,
               meters_per_unit: float = 0.001, title: str | None = None, measure_exact: bool = True,
               diagnostics: list | None = None) -> SiteReport:
    """Write the player for ``animation`` (an exact-form :class:`~mpeg4fa.animate.animation.Animation`) into
    ``out_dir`` (created; files of the same names replaced).

    stream: the FapStream it was decoded from (FAP curves panel).  audio: a PCM WAV (time 0 = sample 0).
    max_targets/basis/normals: the web profile (:func:`.profile.web_profile`).  meters_per_unit: the model
    unit (0.001: millimetres, the default model); the reconstruction error is reported in mm with it.
    measure_exact: also build the exact-form GLB in memory to report its size.  Returns a :class:`SiteReport`.
    """
    from ..export import gltf
    from ..export._common import read_audio

    t0 = time.perf_counter()
    vendor = vendor_dir()
    if not (np.isfinite(meters_per_unit) and meters_per_unit > 0):
        raise ExportError(f"meters_per_unit = {meters_per_unit} must be a positive number")
    audio_info = read_audio(audio)
    prof = web_profile(animation, max_targets, basis=basis, normals=normals)
    unit_mm = float(meters_per_unit) * 1000.0
    out = Path(out_dir)
    files: dict[str, int] = {}
    with atomic_dir(out) as tmp:
        audio_name = None
        if audio_info is not None:
            audio_name = "audio.wav"
            shutil.copyfile(audio_info.path, tmp / audio_name)
        meta = {"form": "web", "web_profile": prof.as_dict(unit_mm)}
        gltf.write(animation, tmp / "face.glb", audio=None if audio_name is None else tmp / audio_name,
                   meters_per_unit=meters_per_unit, coord_targets=prof.targets, normals=normals,
                   extra_meta=meta, diagnostics=diagnostics if diagnostics is not None else [])
        glb = (tmp / "face.glb").read_bytes()
        data = {"title": title or animation.meta.get("stream", "mpeg4fa face"), "fps": float(animation.fps),
                "frames": int(animation.n_frames), "duration": float(animation.duration),
                "clipEnd": float(animation.times[-1]) if animation.n_frames else 0.0,
                "audio": audio_name, "audioDuration": audio_info.duration if audio_info else None,
                "camera": player_camera(animation, meters_per_unit), "background": [0.80, 0.82, 0.85],
                "curves": fap_curves(stream), "profile": prof.as_dict(unit_mm), "three": three_version(),
                "glbFile": "face.glb", "glb": base64.b64encode(glb).decode("ascii")}
        (tmp / "face-data.js").write_text("window.MPEG4FA_PLAYER = " + json.dumps(data, separators=(",", ":"))
                                          + ";\n", encoding="utf-8")
        (tmp / "index.html").write_text(_page(str(data["title"])), encoding="utf-8")
        here = resources.files("mpeg4fa.web")
        for name in PLAYER_FILES:
            (tmp / name).write_bytes((here / name).read_bytes())
        for name in VENDOR_FILES:
            shutil.copyfile(vendor / name, tmp / name)
        files = {p.name: p.stat().st_size for p in sorted(tmp.iterdir())}
    exact_bytes = None
    if measure_exact:
        import io

        doc, parts = gltf.build(animation, diagnostics=[], meters_per_unit=meters_per_unit)
        acc, views = doc.accessors, doc.bufferViews
        doc.accessors, doc.bufferViews = [], []
        d = gltf.to_dict(doc)
        d["accessors"], d["bufferViews"] = acc, views
        buf = io.BytesIO()
        gltf.write_glb(buf, d, parts)
        exact_bytes = buf.tell()
    return SiteReport(out, files, prof, files["face.glb"], exact_bytes, time.perf_counter() - t0,
                      three_version(), unit_mm, audio_info.duration if audio_info else None)
