"""The item functions of the built-in batch tasks: each does what its command does for one file, with the
face model (and other start-up work) taken from the per-process cache of :mod:`mpeg4fa.batch.tasks`.

Every function is ``fn(item, out_path, options) -> figures``: ``item`` is a dict (``path``, and ``timings`` /
``audio`` where the task needs them), ``out_path`` the output file (its folder exists), ``options`` the
command's options by their click parameter names.  Outputs are written atomically and are byte for byte what
the single-file command writes.  Figures are JSON-ready: ``frames``, ``fps``, ``duration_s``,
``active_faps``, ``ranges_exceeded`` (FAPs with values outside their documented range, D10) plus the task's;
``files`` (popped by the worker) lists the output files when a format writes several.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_open, json_default
from ..errors import ValidationError
from .tasks import cached

#: at most this many warning lines are kept per item (the count is kept too)
MAX_WARNINGS = 50


_json_default = json_default


def _finite(o: Any) -> Any:
    """``o`` with non-finite floats as None (what ``mpeg4fa quality --json`` prints)."""
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_finite(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def json_text(data: Any) -> str:
    """The JSON text the CLI's ``--json`` prints (indent 2, UTF-8, a final newline)."""
    return json.dumps(data, indent=2, default=_json_default, ensure_ascii=False) + "\n"


def _write_text(path: Path, text: str) -> None:
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


def stream_figures(stream: Any) -> dict[str, Any]:
    """The corpus figures of a FapStream: frames, fps, duration_s, active_faps (low-level FAPs masked in a
    record, with FAP 1 / FAP 2 counted when used), ranges_exceeded and range_frames (frames × FAPs outside
    the documented range)."""
    from ..quality import range_violations

    mask = np.asarray(stream.mask, bool)
    viol = range_violations(stream)
    return {"frames": int(stream.n_frames), "fps": float(stream.fps), "duration_s": float(stream.duration),
            "active_faps": int(mask.any(axis=0).sum()), "ranges_exceeded": len(viol),
            "range_frames": int(sum(v["count"] for v in viol))}


def _warnings(diags: list) -> dict[str, Any]:
    seen: list[str] = []
    for d in diags:
        text = str(d)
        if text not in seen:
            seen.append(text)
    return {"warnings": seen[:MAX_WARNINGS], "warning_count": len(seen)}


def _decoder_options(o: dict):
    """The decoder options (``mpeg4fa.options``) among a task's click values, as API values (the defaults for
    the ones not given)."""
    from ..options import OPTIONS, DecoderOptions

    return DecoderOptions.from_cli({k: o.get(k) for k in OPTIONS})


def _model(path: str | None, **kw: Any):
    from ..model import load_model

    key = ("model", path, tuple(sorted((k, repr(v)) for k, v in kw.items())))
    return cached(key, lambda: load_model(path, **kw))


# ---- decode ------------------------------------------------------------------------------------------------

def decode_item(item: dict, out_path: Path, o: dict) -> dict[str, Any]:
    """``mpeg4fa decode STREAM -o OUT`` for one stream (same options, same bytes)."""
    from ..animate import decode as decode_all, decode_iter
    from ..export import format_for, write
    from ..fba.streams import iter_stream as iter_fap, read_stream as read_fap   # .fap or FBA (start code)

    path = item["path"]
    fmt_entry = format_for(out_path, o.get("fmt"))
    dec = _decoder_options(o)
    model = _model(o.get("model_path"), **dec.model())
    opts = dec.decode()
    unmasked, mirror = opts["unmasked"], opts["mirror"]
    read_kw = dec.stream()
    stream = read_fap(path, **read_kw)
    diags: list = list(stream.warnings)
    if fmt_entry.name == "npz":
        if unmasked != "interpolate" and not mirror:
            source: Any = iter_fap(path, int(o.get("chunk", 1024)), **read_kw)
            diags = []
        else:
            source = stream

        def chunks():
            for piece in decode_iter(model, source, chunk=int(o.get("chunk", 1024)), exact=not o.get("no_exact"),
                                     **opts):
                diags.extend(piece.warnings)
                yield piece

        files = write(chunks(), out_path, format="npz")
    else:
        anim = decode_all(model, stream, **opts)
        diags.extend(anim.warnings)
        wopts: dict[str, Any] = {"bake": o.get("bake"), "max_targets": o.get("max_targets"),
                                 "usd_skel": o.get("usd_skel"), "audio": item.get("audio"),
                                 "meters_per_unit": o.get("meters_per_unit")}
        wopts = {k: v for k, v in wopts.items() if v not in (None, False)}
        if fmt_entry.module == "mpeg4fa.export.gltf":
            wopts["diagnostics"] = diags
        files = write(anim, out_path, format=fmt_entry.name, **wopts)
    return stream_figures(stream) | _warnings(diags) | {"files": [str(p) for p in files or [out_path]]}


# ---- render ------------------------------------------------------------------------------------------------

def render_item(item: dict, out_path: Path, o: dict) -> dict[str, Any]:
    """``mpeg4fa render STREAM -o OUT.mp4|OUT.png`` for one stream."""
    from ..animate import decode
    from ..fba.streams import read_stream as read_fap   # .fap or an FBA bitstream (by its start code)
    from ..render import check_gl
    from ..render.video import probe_media, render_png, render_video

    check_gl()
    dec = _decoder_options(o)
    model = _model(o.get("model"), **dec.model())
    stream = read_fap(item["path"], **dec.stream())
    anim = decode(model, stream, exact=False, **dec.decode())
    kind = out_path.suffix.lower()
    size = int(o.get("size", 512))
    view = o.get("view", "front")
    aa = o.get("aa")
    use_aa = (kind == ".png") if aa is None else bool(aa)
    figures = stream_figures(stream)
    if kind == ".png":
        fn = o.get("frame_number")
        idx = 0
        if fn is not None:
            numbers = anim.frame_numbers
            if fn < numbers[0] or fn > numbers[-1]:
                raise ValidationError(f"frame {fn} is outside the stream's frames {numbers[0]}..{numbers[-1]}",
                                      source=item["path"])
            idx = int(np.searchsorted(numbers, fn, side="right") - 1)
        render_png(anim, out_path, idx, size=size, view=view, aa=use_aa, overlay=bool(o.get("overlay")),
                   stream=stream)
        figures["video_frames"] = 1
    else:
        n = render_video(anim, out_path, audio=item.get("audio"), size=size, view=view, fps=o.get("fps"),
                         aa=use_aa, overlay=bool(o.get("overlay")), stream=stream)
        info = probe_media(out_path)
        figures.update(video_frames=n, width=info["width"], height=info["height"],
                       video_duration_s=info["video_duration"])
    return figures | _warnings(list(anim.warnings))


# ---- quality -----------------------------------------------------------------------------------------------

def quality_item(item: dict, out_path: Path, o: dict) -> dict[str, Any]:
    """``mpeg4fa quality STREAM --timings T --json`` for one stream: the JSON it prints, as a file."""
    from ..fba.streams import read_stream as read_fap   # .fap or an FBA bitstream (by its start code)
    from ..quality import lipsync_quality, mesh_quality
    from ..speech import read_timings

    timings_path = item.get("timings")
    if not timings_path:
        raise ValidationError("no timings for this stream (give a 'timings' column, --timings or a sibling "
                              "timing file)", source=item["path"])
    dec = _decoder_options(o)
    stream = read_fap(item["path"], **dec.stream())
    alphabet = o.get("alphabet")
    timings = read_timings(timings_path, format=o.get("fmt", "auto"),
                           alphabet=None if alphabet in (None, "auto") else alphabet, tier=o.get("tier"))
    lang = o.get("lang", "en")
    q = lipsync_quality(stream, timings, lang=lang, closure_bound=o.get("closure_bound"))
    mesh_model = o.get("model_path") or o.get("mesh_model")
    if mesh_model is not None:
        q["mesh"] = mesh_quality(_model(mesh_model or None, **dec.model()), stream, timings, lang=lang,
                                 closure_bound=o.get("closure_bound"))
    _write_text(out_path, json_text(_finite(q)))

    def share(key: str) -> float | None:
        s = q[key]["share"]
        return None if not math.isfinite(s) else round(float(s), 6)

    return stream_figures(stream) | {
        "bilabial_share": share("bilabial"), "rounded_share": share("rounded"),
        "labiodental_share": share("labiodental"), "turning_points_per_s": round(q["turning_points_per_s"], 6),
        "jerk_rms": _finite(float(q["jerk_rms"])), "phonemes": len(timings),
        "lipsync_failures": sum(len(q[k]["failures"]) for k in ("bilabial", "rounded", "labiodental")),
    } | _warnings(list(stream.warnings))


# ---- convert -----------------------------------------------------------------------------------------------

def convert_item(item: dict, out_path: Path, o: dict) -> dict[str, Any]:
    """``mpeg4fa fap convert IN OUT`` for one stream (.fap or an FBA bitstream in; the output's format from
    ``--format`` or its suffix, D15)."""
    from ..fba.streams import read_stream, write_stream

    read_kw = _decoder_options(o).stream()
    if o.get("strict"):
        read_kw["range_check"] = "strict"
    s = read_stream(item["path"], **read_kw)
    write_stream(s, out_path, fmt=o.get("fmt"), quant=int(o.get("quant") or 1), intra_every=o.get("intra_every"),
                 alphabet_defaults=read_kw.get("alphabet_defaults", "per_intra"))
    return stream_figures(s) | {"version_read": s.version} | _warnings(list(s.warnings))


# ---- validate ----------------------------------------------------------------------------------------------

_SCENE_SUFFIXES = (".wrl", ".bt", ".gz", ".x3dv")


def validate_item(item: dict, out_path: Path, o: dict) -> dict[str, Any]:
    """``mpeg4fa validate [SCENE] --stream ITEM --json`` for one stream (or ``validate ITEM --json`` for a
    scene), the findings list as a file."""
    from ..errors import ParseError
    from ..fba.streams import read_stream as read_fap   # .fap or an FBA bitstream (by its start code)
    from ..model import default_model_path
    from ..scene import load as load_scene
    from ..validate import validate

    path = item["path"]
    dec = _decoder_options(o)
    kw: dict[str, Any] = dict(select=o.get("select"), ignore=o.get("ignore"), motion=not o.get("no_motion"),
                              face=o.get("face"), strict_bifs=bool(o.get("strict_bifs")),
                              stream_options=dec.stream())
    figures: dict[str, Any] = {}
    if Path(path).suffix.lower() in _SCENE_SUFFIXES:
        findings = validate(path, **{k: v for k, v in kw.items() if k != "stream_options"})
    else:
        scene_path = o.get("scene") or str(default_model_path())
        try:   # parsed once per process (validate reads, never changes, a Scene)
            scene: Any = cached(("scene", scene_path), lambda: load_scene(Path(scene_path)))
        except ParseError:
            scene = scene_path   # validate reports it as SYN001, as the command does
        findings = validate(scene, stream=path, **kw)
        try:
            figures = stream_figures(read_fap(path, **dec.stream()))
        except Exception:  # noqa: BLE001 - the findings already say why the stream does not read
            figures = {}
    _write_text(out_path, json_text([f.as_dict() for f in findings]))
    counts = {s: sum(1 for f in findings if f.severity == s) for s in ("error", "warning", "info")}
    return figures | {"findings_error": counts["error"], "findings_warning": counts["warning"],
                      "findings_info": counts["info"],
                      "findings": [str(f) for f in findings if f.severity != "info"][:MAX_WARNINGS]}


# ---- warm-up -----------------------------------------------------------------------------------------------

def warm(task: str, o: dict) -> None:
    """Load in this process what the task's items will need (imports, the face model), so that worker
    processes forked afterwards start with it (the local engine forks after calling this).  No OpenGL
    context is made here: that is not safe across fork."""
    if task in ("decode", "render"):
        import mpeg4fa.animate  # noqa: F401
        import mpeg4fa.export  # noqa: F401

        dec = _decoder_options(o)
        model = _model(o.get("model_path" if task == "decode" else "model"), **dec.model())
        _warm_decode(model, dec.get("backend", "auto"))
    elif task == "quality":
        import mpeg4fa.quality  # noqa: F401
        import mpeg4fa.speech  # noqa: F401

        mesh_model = o.get("model_path") or o.get("mesh_model")
        if mesh_model is not None:
            _model(mesh_model or None, **_decoder_options(o).model())
    elif task in ("convert", "validate"):
        import mpeg4fa.fap  # noqa: F401


def _warm_decode(model: Any, backend: str) -> None:
    """Decode one neutral frame with every low-level FAP transmitted: the model's decoding plan and kernel
    data are built once here (they are cached on the model)."""
    from ..animate import decode
    from ..fap import FapStream

    mask = np.zeros((1, 68), bool)
    mask[0, 2:] = True
    s = FapStream(fps=25.0, frame_numbers=np.zeros(1, np.int64), mask=mask, values=np.zeros((1, 68), np.float32),
                  viseme=np.zeros((1, 4), np.int16), expression=np.zeros((1, 6), np.int16))
    decode(model, s, exact=False, backend=backend)


# ---- retarget ----------------------------------------------------------------------------------------------

def retarget_item(item: dict, out_path: Path, o: dict) -> dict[str, Any]:
    """``mpeg4fa retarget IN -o OUT --to|--from|--onto ...`` for one input (docs/rigs.md)."""
    from ..rigs.retarget import retarget_file

    keys = ("to", "from_", "onto", "map_file", "fmt", "viseme_format", "fps", "capture_fps", "highlevel",
            "lenient")
    opts = {k: o[k] for k in keys if k in o and o[k] is not None}
    if not any(opts.get(k) for k in ("to", "from_", "onto")):
        opts["to"] = "arkit"                       # the default bridge: ARKit-52 weight curves
    read_options = {k: v for k, v in _decoder_options(o).stream().items() if k != "lenient"}
    summary, diags = retarget_file(item["path"], str(out_path), read_options=read_options, **opts)
    figures = {k: v for k, v in summary.items() if k != "output" and isinstance(v, (int, float, str))}
    return figures | _warnings(list(diags))
