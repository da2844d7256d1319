"""``mpeg4fa web STREAM [--audio A.wav] [-m face.wrl] -o site/ [--serve [--port N]]``: a static web page that
plays the face with its sound (three.js, GLB in the web profile; docs/web.md).  ``--rig arkit``: the model
with the 52 ARKit blendshapes instead; a ``.glb`` STREAM: that GLB's own animation."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ._common import (InputPath, echo_json, json_option, model_option, output_option, port_option,
                      progress_option, quiet_option)
from ._decoding import decoding_options


def _mb(n: int | None) -> str:
    return "-" if n is None else f"{n / 1e6:.2f} MB"


@click.command("web")
@click.argument("stream", required=False, type=InputPath())
@model_option()
@output_option("Folder of the page (created; its files replaced).", folder=True, path_type=Path)
@click.option("--audio", type=InputPath(path_type=Path),
              help="PCM WAV played with the animation (its time 0 = the stream's time 0).")
@click.option("--max-targets", type=click.IntRange(min=1), default=64, show_default=True,
              help="Most morph targets per mesh (exact reductions first, else a truncated SVD basis).")
@click.option("--basis", type=click.Choice(["stream", "model"]), default="stream", show_default=True,
              help="SVD of the stream's baked animation, or of the model's targets (stream-independent).")
@click.option("--morph-normals/--no-morph-normals", default=False, show_default=True,
              help="Smooth normals with per-target normal deltas (else flat shading, exact under morphs).")
@click.option("--meters-per-unit", type=click.FloatRange(min=0, min_open=True), default=0.001,
              show_default=True, help="Model unit in metres (0.001: millimetres, the default model).")
@click.option("--max-error", type=click.FloatRange(min=0), default=0.1, show_default=True,
              help="Reconstruction error bound in mm: a warning above it (exit 1 with --strict).")
@click.option("--rig", type=click.Choice(["arkit"]), default=None,
              help="Play the model with the rig's named morph targets (52 ARKit blendshapes baked from the tables, "
              "as 'mpeg4fa decode --rig arkit' writes) and the stream's weights, instead of the web profile.")
@click.option("--map", "rig_map", type=InputPath(), help="--rig: your own mapping TOML.")
@click.option("--title", default=None, help="Page title (default: the stream's name).")
@click.option("--serve", is_flag=True, help="Then serve the folder on http://127.0.0.1:PORT/ until Ctrl-C "
              "(without STREAM: serve an existing page).")
@port_option(0, "Port for --serve (0: a free one).")
@click.option("--strict", is_flag=True, help="Exit 1 when the error exceeds --max-error.")
@decoding_options("scene", "model", "stream", "decode")
@progress_option
@json_option
@quiet_option
def web(stream, model_path, output, audio, max_targets, basis, morph_normals, meters_per_unit, max_error,
        rig, rig_map, title, serve, port, strict, decoding, show_progress, as_json, quiet):
    """Write a self-contained web page (index.html, face.glb, the audio, three.js, the player) that plays
    STREAM on the face locked to the sound, with play/pause, scrubbing, an orbit camera and the FAP curves."""
    from ..web import ERROR_GOAL_MM, serve as make_server

    status = 0
    if stream is None:
        if not serve:
            raise click.UsageError("give a STREAM (.fap), or --serve to serve an existing page")
    elif rig is not None or str(stream).lower().endswith(".glb"):
        _glb_page(stream, model_path, output, audio, rig, rig_map, meters_per_unit, title, as_json, quiet, decoding)
    else:
        from ..animate import decode
        from ..fba.streams import read_stream as read_fap   # .fap or an FBA bitstream (by its start code)
        from ..model import load_model
        from ..web import write_site

        if audio is not None:                           # one line naming the WAV: PATH: error: message
            from ..errors import ExportError, ValidationError
            from ..export._common import read_audio

            try:
                read_audio(audio)
            except ExportError as exc:
                raise ValidationError(exc.message.removeprefix(f"{audio}: "), source=str(audio)) from None
        model = load_model(model_path, **decoding.model())
        fap_stream = read_fap(stream, **decoding.stream())
        anim = decode(model, fap_stream, **decoding.decode())
        diags = list(fap_stream.warnings) + list(anim.warnings)
        report = write_site(anim, output, stream=fap_stream, audio=audio, max_targets=max_targets, basis=basis,
                            normals=morph_normals, meters_per_unit=meters_per_unit, title=title or Path(stream).stem,
                            diagnostics=diags)
        audio_s = report.as_dict().get("audio_seconds")
        if audio_s is not None and audio_s < anim.duration - 1.0 / anim.fps:
            diags.append(f"{audio}: warning: the sound ({audio_s:.2f} s) ends before the stream "
                         f"({anim.duration:.2f} s): playback stops when the sound ends")
        err_mm = report.profile.error_max * report.unit_mm
        over = err_mm > max_error
        if over:
            diags.append(f"{output}: warning: web-profile error {err_mm:.3f} mm exceeds --max-error {max_error:g} mm "
                         f"(raise --max-targets)")
            status = 1 if strict else 0
        if not quiet:
            for d in diags:
                click.echo(str(d), err=True)
        if as_json:
            echo_json({**report.as_dict(), "error_goal_mm": ERROR_GOAL_MM, "max_error_mm": max_error,
                       "over_bound": over})
        else:
            p = report.profile
            click.echo(f"wrote {output}/ ({len(report.files)} files: {', '.join(report.files)})")
            for c in p.coords:
                click.echo(f"  coord {c.coord}: {c.exact} exact targets -> {c.kept} ({c.method}), "
                           f"{c.vertices} vertices, error max {c.error_max * report.unit_mm:.4f} mm, "
                           f"rms {c.error_rms * report.unit_mm:.4f} mm")
            click.echo(f"web profile: at most {p.targets_max} morph targets per mesh (limit {max_targets}, basis "
                       f"{basis}, morph normals {'kept' if morph_normals else 'dropped'}), error max {err_mm:.4f} mm "
                       f"(bound {max_error:g} mm)")
            click.echo(f"GLB {_mb(report.glb_bytes)} (exact form {_mb(report.exact_glb_bytes)}); page "
                       f"{_mb(sum(report.files.values()))} in all; three.js {report.three_version}; "
                       f"{report.seconds:.2f} s")
    if serve:
        server = make_server(output, port)
        click.echo(f"serving {output}/ on {server.url} (Ctrl-C to stop)", err=True)
        sys.stderr.flush()
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            pass
        finally:
            server.close()
    if status:
        click.get_current_context().exit(status)


def _glb_page(stream, model_path, output, audio, rig, rig_map, meters_per_unit, title, as_json, quiet, decoding):
    """``--rig arkit`` (the rig GLB of STREAM) or a ``.glb`` STREAM (played as it is)."""
    from ..errors import ValidationError
    from ..export._common import read_audio
    from ..web.glbsite import rig_camera, rig_glb, write_glb_site

    if audio is not None:
        from ..errors import ExportError

        try:
            read_audio(audio)
        except ExportError as exc:
            raise ValidationError(exc.message.removeprefix(f"{audio}: "), source=str(audio)) from None
    if str(stream).lower().endswith(".glb"):
        if rig is not None or model_path is not None:
            raise click.UsageError("a .glb STREAM is played as it is: --rig and -m do not apply")
        try:
            glb = Path(stream).read_bytes()
        except OSError as exc:
            raise ValidationError(exc.strerror or str(exc), source=str(stream)) from None
        report = write_glb_site(glb, output, audio=audio, camera=None, title=title or Path(stream).stem,
                                srgb_colors=None, source=str(stream))
        what = "GLB as given"
        diags = []
    else:
        from ..fba.streams import read_stream
        from ..model import load_model

        model = load_model(model_path, **decoding.model())
        fap_stream = read_stream(stream, **decoding.stream())
        glb = rig_glb(model, fap_stream, rig, rig_map, meters_per_unit)
        report = write_glb_site(glb, output, stream=fap_stream, audio=audio,
                                camera=rig_camera(model, meters_per_unit), title=title or Path(stream).stem)
        what = f"{rig} rig"
        diags = list(fap_stream.warnings)
    if not quiet:
        for d in diags:
            click.echo(str(d), err=True)
    s = report.summary
    if as_json:
        echo_json({"folder": str(output), "files": report.files, "glb_bytes": report.glb_bytes, "rig": s["rig"],
                   "targets_max": s["targets_max"], "animations": s["animations"], "duration": s["duration"],
                   "three": report.three_version, "seconds": report.seconds})
    else:
        click.echo(f"wrote {output}/ ({len(report.files)} files: {', '.join(report.files)})")
        click.echo(f"{what}: at most {s['targets_max']} morph targets per mesh, {s['animations']} animation(s) of "
                   f"{s['duration']:.2f} s; GLB {_mb(report.glb_bytes)}; three.js {report.three_version}; "
                   f"{report.seconds:.2f} s")
