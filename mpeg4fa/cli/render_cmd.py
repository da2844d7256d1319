"""``mpeg4fa render`` (PNG / MP4 of a FAP stream, side-by-side comparison) and ``mpeg4fa sheet`` (the FAP
contact sheet).  Headless: pyvista/VTK off-screen on EGL (OSMesa fallback); no display needed."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import (InputPath, echo_json, json_option, model_option, output_option, progress_bar,
                      progress_option, quiet_option)
from ._decoding import decoding_options

VIEW_CHOICES = ("front", "three-quarter", "profile")


def _decode(stream_path: str, model, decoding):
    import mpeg4fa

    from ..fba.streams import read_stream

    st = read_stream(stream_path, **decoding.stream())   # .fap or FBA bitstream (by its start code)
    return st, mpeg4fa.decode(model, st, exact=False, **decoding.decode())  # the renderer needs baked points


def _frame_index(anim, number: int) -> int:
    """Index of the frame shown at frame number ``number`` (the last decoded frame numbered ≤ it, D6)."""
    import numpy as np

    fn = anim.frame_numbers
    if number < fn[0] or number > fn[-1]:
        raise click.BadParameter(f"frame {number} is outside the stream's frames {fn[0]}..{fn[-1]}",
                                 param_hint="--frame")
    return int(np.searchsorted(fn, number, side="right") - 1)


@click.command()
@click.argument("stream", type=InputPath())
@model_option(dest="model")
@output_option("out.mp4 (H.264 video) or frame.png (one frame).")
@click.option("--audio", type=InputPath(),
              help="Sound file muxed into the MP4 from t = 0, padded/cut to the stream's duration.")
@click.option("--size", type=click.IntRange(16, 4096), default=512, show_default=True,
              help="Image height and width per face, pixels (even for MP4).")
@click.option("--view", type=click.Choice(VIEW_CHOICES), default="front", show_default=True)
@click.option("--fps", type=click.FloatRange(0, 1000, min_open=True), default=None,
              help="Video frame rate (default: the stream's).")
@click.option("--frame", "frame_number", type=int, default=None,
              help="For a PNG: the frame number to render (default: the first).")
@click.option("--compare", type=InputPath(), default=None,
              help="A second .fap stream rendered beside STREAM (same model), each labelled.")
@click.option("--label", "labels", multiple=True, help="Labels of the compared streams (default: file names).")
@click.option("--overlay", is_flag=True, help="Draw the 84 feature points and the frame's FAP values.")
@click.option("--aa/--no-aa", default=None, help="Anti-aliasing (default: on for PNG, off for MP4).")
@decoding_options("scene", "model", "stream", "decode")
@progress_option
@json_option
@quiet_option
def render(stream: str, model: str | None, output: str, audio: str | None, size: int, view: str,
           fps: float | None, frame_number: int | None, compare: str | None, labels: tuple[str, ...], overlay: bool,
           aa: bool | None, decoding, show_progress: bool, as_json: bool, quiet: bool) -> None:
    """Render a FAP STREAM on a face model to an MP4 video or a PNG frame (headless)."""
    out = Path(output)
    kind = out.suffix.lower()
    if kind not in (".mp4", ".png"):
        raise click.BadParameter(f"{output}: expected a .mp4 or .png file name", param_hint="-o/--output")
    if kind == ".mp4" and size % 2:
        raise click.BadParameter(f"{size} is odd: H.264 needs an even size", param_hint="--size")
    if kind == ".png" and audio:
        raise click.BadParameter("--audio needs an .mp4 output", param_hint="--audio")
    if kind == ".mp4" and frame_number is not None:
        raise click.BadParameter("--frame needs a .png output", param_hint="--frame")
    import mpeg4fa
    from ..render import check_gl
    from ..render.video import probe_media, render_compare, render_png, render_video

    check_gl()
    face = mpeg4fa.load_model(model, **decoding.model())
    st, anim = _decode(stream, face, decoding)
    use_aa = (kind == ".png") if aa is None else aa
    result: dict = {"output": str(out)}
    with progress_bar(show_progress and not quiet and kind == ".mp4", "rendering") as bar:
        if compare is not None:
            st2, anim2 = _decode(compare, face, decoding)
            names = list(labels) if labels else [Path(stream).name, Path(compare).name]
            if len(names) != 2:
                raise click.BadParameter(f"{len(names)} labels for 2 streams", param_hint="--label")
            idx = _frame_index(anim, frame_number) if frame_number is not None else None
            n = render_compare([anim, anim2], names, out, frame=idx, audio=audio, size=size, view=view, fps=fps,
                               progress=bar, aa=use_aa, overlay=overlay, streams=[st, st2])
        elif kind == ".png":
            idx = _frame_index(anim, frame_number) if frame_number is not None else 0
            render_png(anim, out, idx, size=size, view=view, aa=use_aa, overlay=overlay, stream=st)
            n = 1
            result["frame_number"] = int(anim.frame_numbers[idx])
        else:
            n = render_video(anim, out, audio=audio, size=size, view=view, fps=fps, progress=bar, aa=use_aa,
                             overlay=overlay, stream=st)
    result["frames"] = n
    if kind == ".mp4":
        info = probe_media(out)
        result.update(width=info["width"], height=info["height"], fps=info["fps"],
                      duration=info["video_duration"], audio_duration=info["audio_duration"])
    for w in ([] if quiet else list(st.warnings) + list(anim.warnings)):
        click.echo(str(w), err=True)
    if as_json:
        echo_json(result)
    elif kind == ".mp4":
        extra = f", audio {result['audio_duration']:.2f} s" if result.get("audio_duration") else ""
        click.echo(f"wrote {out}: {n} frames {result['width']}x{result['height']} at {result['fps']:g} fps, "
                   f"{result['duration']:.2f} s{extra}")
    else:
        click.echo(f"wrote {out}")


@click.command()
@click.argument("deprecated_model", metavar="[MODEL]", required=False, type=InputPath())
@model_option(dest="model")
@output_option("sheet.png")
@click.option("--high-level", is_flag=True, help="Add visemes 1..14 and expressions 1..6.")
@click.option("--cell", type=click.IntRange(32, 1024), default=160, show_default=True,
              help="Size of one face image, pixels.")
@click.option("--columns", type=click.IntRange(1, 20), default=4, show_default=True,
              help="FAP blocks (negative, neutral, positive) per row.")
@click.option("--whole-face", is_flag=True, help="Show the whole face in every cell (no region crop).")
@click.option("--fraction", type=click.FloatRange(0, 1, min_open=True), default=0.5, show_default=True,
              help="Extreme = this fraction of the documented range (capped, see docs/render.md).")
@click.option("--fap", "faps", multiple=True, type=click.IntRange(3, 68), help="Only these FAPs (repeatable).")
@click.option("--view", type=click.Choice(VIEW_CHOICES), default="front", show_default=True)
@decoding_options("scene", "model", "decode")
@progress_option
@json_option
@quiet_option
def sheet(deprecated_model: str | None, model: str | None, output: str, high_level: bool, cell: int, columns: int,
          whole_face: bool, fraction: float, faps: tuple[int, ...], view: str, decoding, show_progress: bool,
          as_json: bool, quiet: bool) -> None:
    """Contact sheet of every FAP at its extremes beside the neutral face of the model (-m/--model; default:
    the default face), labelled with FAP number and name.  (A positional MODEL still works but is
    deprecated.)"""
    if deprecated_model is not None:
        if model is not None:
            raise click.UsageError("give the model once: -m/--model (the positional MODEL is deprecated)")
        click.echo("warning: the positional MODEL is deprecated; use -m/--model", err=True)
        model = deprecated_model
    if Path(output).suffix.lower() != ".png":
        raise click.BadParameter(f"{output}: expected a .png file name", param_hint="-o/--output")
    import mpeg4fa
    from ..render import check_gl
    from ..render.sheet import contact_sheet

    check_gl()
    face = mpeg4fa.load_model(model, **decoding.model())
    with progress_bar(show_progress and not quiet, "sheet") as bar:
        info = contact_sheet(face, output, high_level=high_level, cell=cell, columns=columns, crop=not whole_face,
                             fraction=fraction, view=view, faps=list(faps) or None,
                             decode_options=decoding.decode(), progress=bar)
    if as_json:
        echo_json({"output": output, **info})
        return
    w, h = info["size"]
    click.echo(f"wrote {output}: {info['entries']} entries, {w}x{h}")
    if info["missing_tables"] and not quiet:
        click.echo(f"no table for: {', '.join(info['missing_tables'])}", err=True)
