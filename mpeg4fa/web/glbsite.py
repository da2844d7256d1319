"""The player for a GLB that is already made (issue 25, "ARKit-rig GLBs when that exists"): the model with the
52 ARKit blendshapes and the stream's weights (:func:`mpeg4fa.rigs.glb.write_rig_glb`, ``mpeg4fa web STREAM
--rig arkit``), or any animated GLB given as input (``mpeg4fa web animated.glb``, e.g. from ``mpeg4fa retarget
--onto avatar.glb``).  The page is the same player (:mod:`.site`): its clock is the audio element's, the mixer
plays the GLB's first animation (every animation, when several)."""

from __future__ import annotations

import base64
import json
import struct
import tempfile
from pathlib import Path
from typing import Any

from .._io import atomic_dir
from ..errors import ParseError
from .site import PLAYER_FILES, VENDOR_FILES, SiteReport, _page, fap_curves, player_camera, three_version, vendor_dir


def glb_json(glb: bytes, source: str = "<glb>") -> dict[str, Any]:
    """The JSON chunk of a GLB (binary glTF 2.0); ParseError at the byte offset when it is not one."""
    if len(glb) < 20 or glb[:4] != b"glTF":
        raise ParseError("not a binary glTF file (no 'glTF' magic)", source=source, byte_offset=0)
    version, length = struct.unpack_from("<II", glb, 4)
    if version != 2:
        raise ParseError(f"glTF version {version} (the player reads 2)", source=source, byte_offset=4)
    n, kind = struct.unpack_from("<I4s", glb, 12)
    if kind != b"JSON" or 20 + n > len(glb):
        raise ParseError("the first chunk is not a complete JSON chunk", source=source, byte_offset=12)
    try:
        doc = json.loads(glb[20:20 + n].decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ParseError(f"the JSON chunk does not parse: {exc}", source=source, byte_offset=20) from None
    if not isinstance(doc, dict):
        raise ParseError("the JSON chunk is not an object", source=source, byte_offset=20)
    return doc


def glb_summary(doc: dict[str, Any]) -> dict[str, Any]:
    """Morph targets per mesh (most), their names, the animations' duration (s, from the samplers' input
    accessors' max), fps and rig from ``extras.mpeg4fa``."""
    acc = doc.get("accessors") or []
    duration, n_anim = 0.0, 0
    for anim in doc.get("animations") or []:
        n_anim += 1
        for s in anim.get("samplers") or []:
            a = acc[s["input"]] if isinstance(s.get("input"), int) and s["input"] < len(acc) else {}
            mx = a.get("max") or [0.0]
            duration = max(duration, float(mx[0]))
    most, names = 0, []
    for mesh in doc.get("meshes") or []:
        for prim in mesh.get("primitives") or []:
            k = len(prim.get("targets") or [])
            if k > most:
                most, names = k, list((mesh.get("extras") or {}).get("targetNames") or [])
    meta = (doc.get("extras") or {}).get("mpeg4fa") or {}
    fps = float(meta.get("fps") or 25.0)
    return {"targets_max": most, "target_names": names, "duration": duration, "animations": n_anim,
            "fps": fps if fps > 0 else 25.0, "rig": meta.get("rig")}


def rig_glb(model: Any, stream: Any, rig_name: str = "arkit", rig_map: str | None = None,
            meters_per_unit: float = 0.001) -> bytes:
    """The GLB of ``mpeg4fa decode STREAM --rig RIG`` in memory: ``model`` with the rig's named morph targets
    animated by the stream's weights, the head track on node ``Head``."""
    from ..rigs import load_rig, stream_to_curves
    from ..rigs.glb import head_track, write_rig_glb
    from ..rigs.solve import effective_faps

    rig = load_rig(rig_name, rig_map)
    curves = stream_to_curves(stream, rig)
    head = head_track(model, effective_faps(stream), stream.frame_numbers, stream.fps)
    with tempfile.TemporaryDirectory(prefix="mpeg4fa-rig-") as d:
        path = Path(d) / "face.glb"
        write_rig_glb(model, rig, curves, path, head=head, meters_per_unit=meters_per_unit)
        return path.read_bytes()


def write_glb_site(glb: bytes, out_dir: str | Path, *, stream: Any = None, audio: str | Path | None = None,
                   camera: dict[str, Any] | None = None, title: str = "mpeg4fa face", srgb_colors: bool | None = True,
                   source: str = "<glb>") -> SiteReport:
    """Write the player page for ``glb`` (bytes) into ``out_dir``.  stream: the FAP stream it was made from
    (the curves panel; None: no curves).  camera: the player's initial camera (None: framed on the model's
    bounds in the page).  srgb_colors: the GLB's colours are VRML display values (mpeg4fa's own GLBs), else
    glTF linear ones; None: decided by the GLB's ``asset.generator`` (mpeg4fa's).  Returns a :class:`SiteReport` (its ``profile`` is None: the GLB is used as it is)."""
    import shutil
    import time
    from importlib import resources

    from ..export._common import read_audio

    t0 = time.perf_counter()
    vendor = vendor_dir()
    doc = glb_json(glb, source)
    summary = glb_summary(doc)
    if srgb_colors is None:
        srgb_colors = str((doc.get("asset") or {}).get("generator", "")).startswith("mpeg4fa")
    audio_info = read_audio(audio)
    out = Path(out_dir)
    with atomic_dir(out) as tmp:
        audio_name = None
        if audio_info is not None:
            audio_name = "audio.wav"
            shutil.copyfile(audio_info.path, tmp / audio_name)
        (tmp / "face.glb").write_bytes(glb)
        fps = float(stream.fps) if stream is not None else summary["fps"]
        frames = int(stream.n_frames) if stream is not None else int(round(summary["duration"] * fps)) + 1
        duration = float(stream.duration) if stream is not None else summary["duration"]
        data = {"title": title, "fps": fps, "frames": frames, "duration": duration, "clipEnd": summary["duration"],
                "audio": audio_name, "audioDuration": audio_info.duration if audio_info else None,
                "camera": camera, "background": [0.80, 0.82, 0.85], "curves": fap_curves(stream), "profile": None,
                "rig": summary["rig"], "targets": summary["targets_max"], "srgbColors": bool(srgb_colors),
                "three": three_version(), "glbFile": "face.glb", "glb": base64.b64encode(glb).decode("ascii")}
        (tmp / "face-data.js").write_text("window.MPEG4FA_PLAYER = " + json.dumps(data, separators=(",", ":"))
                                          + ";\n", encoding="utf-8")
        (tmp / "index.html").write_text(_page(title), encoding="utf-8")
        here = resources.files("mpeg4fa.web")
        for name in PLAYER_FILES:
            (tmp / name).write_bytes((here / name).read_bytes())
        for name in VENDOR_FILES:
            shutil.copyfile(vendor / name, tmp / name)
        files = {p.name: p.stat().st_size for p in sorted(tmp.iterdir())}
    report = SiteReport(out, files, None, files["face.glb"], None, time.perf_counter() - t0, three_version(), 1.0,
                        audio_info.duration if audio_info else None)
    report.summary = summary
    return report


def rig_camera(model: Any, meters_per_unit: float = 0.001) -> dict[str, Any]:
    """The player's front camera for ``model`` (as :func:`.site.player_camera` frames a decoded animation)."""
    from ..animate import decode
    from ..fap.stream import FapStream

    return player_camera(decode(model, FapStream.empty(1)), meters_per_unit)
