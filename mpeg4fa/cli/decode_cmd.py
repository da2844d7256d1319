"""``mpeg4fa decode STREAM.fap [--model SCENE] -o OUT.npz``: decode a FAP stream on a face model."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import (InputPath, echo_json, format_option, json_option, model_option, output_option, progress,
                      progress_option, quiet_option)
from ._decoding import decoding_options
from .export_cmd import export_options, export_animation, format_summary


def _token_columns(diags, stream_path) -> None:
    """Give D11 warnings the column of the token they name (the FapStream keeps record lines only)."""
    want = [d for d in diags if d.code == "D11" and d.line and d.col is None and "token" in d.extra]
    if not want or stream_path is None:
        return
    try:
        with open(stream_path, "rb") as f:
            lines = f.read().decode("utf-8", errors="replace").splitlines()
    except OSError:
        return
    import re

    for d in want:
        if d.line > len(lines):
            continue
        text = lines[d.line - 1]
        toks = [(m.start() + 1, m.group()) for m in re.finditer(r"[^ \t]+", text)]
        k = int(d.extra["token"])
        if 0 <= k < len(toks):
            d.col = toks[k][0]


@click.command("decode")
@click.argument("stream", required=False, type=InputPath())
@model_option()
@output_option("Output file (or folder for sequences).", dir_okay=True)
@format_option("Export format (npz, glb, gltf, usdc, usda, obj, ply); default: from the output suffix.",
               default=None)
@decoding_options("scene", "model", "stream", "decode")
@click.option("--chunk", type=click.IntRange(1), default=1024, show_default=True,
              help="Frames decoded per chunk (memory does not grow with the stream).")
@click.option("--no-exact", is_flag=True, help="Skip the morph-target form (npz only needs baked points).")
@click.option("--rig", type=click.Choice(["arkit"]), default=None,
              help="glb: exactly the rig's named morph targets (52 ARKit shapes baked from the tables) and their "
                   "weight animation (docs/rigs.md).")
@click.option("--map", "rig_map", type=InputPath(), help="--rig: your own mapping TOML.")
@export_options(with_format=False)
@json_option
@progress_option
@quiet_option
def decode(stream, model_path, output, fmt, decoding, chunk, no_exact, rig, rig_map, bake, max_targets, usd_skel,
           audio, meters_per_unit, as_json, show_progress, quiet):
    """Decode STREAM (.fap, or an FBA bitstream recognised by its start code) on a face model and write meshes per
    frame (NPZ layout: docs/decoder.md).

    Without STREAM, the scene's FAP node is decoded as one frame (D17).
    """
    from ..animate import decode as decode_all, decode_iter
    from ..export import format_for, write
    from ..model import load_model

    fmt_entry = format_for(output, fmt)
    if rig is not None:
        from ..rigs.cli_support import decode_rig

        decode_rig(stream, model_path, output, rig, rig_map, lenient=decoding.get("lenient"),
                   meters_per_unit=meters_per_unit, as_json=as_json, quiet=quiet)
        return
    model = load_model(model_path, **decoding.model())
    opts = decoding.decode()
    backend = opts["backend"]
    read_opts = decoding.stream()
    diags = []
    ran: dict = {}          # what the decoder ran (issue 20): backend, kernel variant, streaming stores
    streaming = (stream is not None and fmt_entry.name == "npz" and opts["unmasked"] != "interpolate"
                 and opts["mirror"] is False)
    fap_stream = None
    if stream is not None and not streaming:
        from ..fba.streams import read_stream

        fap_stream = read_stream(stream, **read_opts)
        diags += list(fap_stream.warnings)
    if fmt_entry.name == "npz":
        if streaming:
            from ..fba.streams import iter_stream

            source = iter_stream(stream, chunk, **read_opts)
            n_chunks = None
        else:
            source = fap_stream
            total = fap_stream.n_frames if fap_stream is not None else 1
            n_chunks = max(1, -(-total // chunk))

        def chunks():
            for piece in decode_iter(model, source, chunk=chunk, exact=not no_exact, **opts):
                diags.extend(piece.warnings)
                ran.update({k: v for k, v in piece.meta.items() if k.startswith(("backend", "kernel_"))})
                yield piece

        files = write(progress(chunks(), n_chunks, "decode", enabled=show_progress), output,
                      format=fmt_entry.name)
        rows = [{"path": str(p), "bytes": Path(p).stat().st_size} for p in files or [output]]
        summary = {"format": "npz", "files": rows, "bytes": sum(r["bytes"] for r in rows)}
    else:
        anim = decode_all(model, fap_stream, **opts)
        diags.extend(anim.warnings)
        ran.update({k: v for k, v in anim.meta.items() if k.startswith(("backend", "kernel_"))})
        summary = export_animation(anim, Path(output), format_=fmt_entry.name, bake=bake, max_targets=max_targets,
                                   usd_skel=usd_skel, audio=audio, meters_per_unit=meters_per_unit,
                                   show_progress=show_progress, diagnostics=diags)
    if not quiet:
        _token_columns(diags, stream)
        seen = set()
        for d in diags:
            text = str(d)
            if text not in seen:
                seen.add(text)
                click.echo(text, err=True)
    summary.update(ran or {"backend": backend})
    if as_json:
        echo_json({**summary, "frames": None if fap_stream is None and stream is not None else
                   (fap_stream.n_frames if fap_stream is not None else 1),
                   "warnings": [str(d) for d in diags]})
    elif not quiet:
        click.echo(format_summary(summary), err=True)
