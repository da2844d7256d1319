"""One retarget run as a library call: FAP stream <-> ARKit weights, Oculus visemes, Rhubarb cues; animate an
avatar GLB (issue 24; docs/rigs.md).  ``mpeg4fa retarget`` and ``mpeg4fa batch retarget`` both call
:func:`retarget_file`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import Diagnostic, ValidationError


def _out_format(output: str, fmt: str | None, allowed: tuple[str, ...]) -> str:
    if fmt:
        if fmt not in allowed:
            raise ValidationError(f"--format {fmt}: expected one of {', '.join(allowed)}")
        return fmt
    suf = Path(output).suffix.lower().lstrip(".")
    if suf in allowed:
        return suf
    raise ValidationError(f"cannot tell the output format of {output!r}: use --format ({', '.join(allowed)})")


def output_suffix(to: str | None = None, from_: str | None = None, onto: str | None = None,
                  fmt: str | None = None) -> str:
    """The output suffix a retarget run writes by default (batch output names)."""
    if from_ is not None:
        return ".fap"
    if onto is not None:
        return ".glb"
    default = {"arkit": "csv", "oculus": "json", "rhubarb": "tsv"}.get(to or "arkit", "csv")
    return "." + (fmt or default)


def retarget_file(input: str, output: str, *, to: str | None = None, from_: str | None = None,
                  onto: str | None = None, map_file: str | None = None, fmt: str | None = None,
                  viseme_format: str = "auto", fps: float = 25.0, capture_fps: float = 60.0,
                  highlevel: bool = False, lenient: bool = False,
                  read_options: dict[str, Any] | None = None) -> tuple[dict[str, Any], list[Diagnostic]]:
    """Run one conversion (exactly one of ``to``, ``from_``, ``onto``); returns (summary, warnings).  The output
    is written atomically; bad input raises a positioned :class:`~mpeg4fa.errors.Mpeg4faError`.
    read_options: more keywords of the FAP stream reader (``mpeg4fa.options`` stage "stream")."""
    from .. import rigs

    if sum(x is not None for x in (to, from_, onto)) != 1:
        raise ValidationError("give exactly one of --to, --from, --onto")
    diags: list[Diagnostic] = []
    summary: dict = {"output": output}
    if from_ is not None:
        from ..fap import write_fap

        if from_ == "arkit":
            rig = rigs.load_rig("arkit", map_file)
            curves = rigs.read_arkit(input, lenient=lenient, fps=capture_fps)
        else:
            from .visemes import read_rhubarb, read_visemes

            rig = rigs.load_rig("oculus", None if from_ == "rhubarb" else map_file)
            if from_ == "rhubarb":
                curves = read_rhubarb(input, rigs.load_cues(map_file), fps=fps)
            else:
                curves = read_visemes(input, rig, fps=fps, lenient=lenient, format=viseme_format)
        diags += curves.warnings
        if curves.n_frames == 0:
            from ..errors import ParseError

            raise ParseError("no frames (nothing to convert)", source=str(input))
        stream = rigs.curves_to_stream(curves, rig, fps=fps, highlevel=highlevel)
        write_fap(stream, output)
        summary.update(frames=stream.n_frames, fps=fps, faps=[j + 1 for j in range(68) if stream.mask[:, j].any()])
    else:
        from ..fba.streams import read_stream as read_fap   # .fap or an FBA bitstream (by its start code)

        stream = read_fap(input, lenient=lenient, **(read_options or {}))
        diags += stream.warnings
        if onto is not None:
            from .glb import animate_onto

            rig_list = [rigs.load_rig("arkit", map_file), rigs.load_rig("oculus")]
            by_rig = {r.name: rigs.stream_to_curves(stream, r) for r in rig_list}
            summary.update(animate_onto(onto, by_rig, rig_list, output, diags))
        elif to == "arkit":
            rig = rigs.load_rig("arkit", map_file)
            curves = rigs.stream_to_curves(stream, rig)
            kind = _out_format(output, fmt, ("csv", "json"))
            (rigs.write_arkit_csv if kind == "csv" else
             lambda c, p, f: rigs.write_weight_json(c, p, f, "arkit"))(curves, output, stream.fps)
            summary.update(frames=curves.n_frames, format=kind)
        elif to == "oculus":
            from .visemes import write_oculus_json

            _out_format(output, fmt, ("json",))
            rig = rigs.load_rig("oculus", map_file)
            curves = rigs.stream_to_curves(stream, rig)
            write_oculus_json(curves, output, stream.fps)
            summary.update(frames=curves.n_frames, format="json")
        else:
            from .visemes import cue_track, write_rhubarb

            kind = _out_format(output, fmt, ("tsv", "json"))
            rig = rigs.load_rig("oculus")
            curves = rigs.stream_to_curves(stream, rig)
            cues = cue_track(curves.weights, curves.times, rigs.load_cues(map_file), stream.fps)
            write_rhubarb(cues, output, kind)
            summary.update(cues=len(cues), format=kind)
    return summary, diags
