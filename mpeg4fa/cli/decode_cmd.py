"""``mpeg4fa decode STREAM.fap [--model SCENE] -o OUT.npz``: decode a FAP stream on a face model."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import echo_json, json_option, progress
from ._fba import fba_read_options
from .export_cmd import export_options, export_animation, format_summary


def _mirror(value: str) -> bool | str:
    return {"off": False, "on": True, "lr": "lr", "io": "io"}[value]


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
@click.argument("stream", required=False, type=click.Path(dir_okay=False))
@click.option("-m", "--model", "model_path", type=click.Path(dir_okay=False),
              help="Face scene (.wrl, .wrl.gz, .bt); default: the embedded default model.")
@click.option("-o", "--output", required=True, type=click.Path(), help="Output file (or folder for sequences).")
@click.option("--format", "fmt", default=None, help="Export format (npz, glb, gltf, usdc, usda, obj, ply); "
              "default: from the output suffix.")
@click.option("--unmasked", type=click.Choice(["hold", "zero", "interpolate"]), default="hold", show_default=True,
              help="Value of FAPs not transmitted in a frame (D6).")
@click.option("--beyond", type=click.Choice(["extrapolate", "clamp"]), default="extrapolate", show_default=True,
              help="FAP values beyond the outer interval borders (D3).")
@click.option("--table-units", type=click.Choice(["fapu", "model"]), default="fapu", show_default=True,
              help="FaceDefMesh displacements per FAPU or per model unit (D3).")
@click.option("--transform-units", type=click.Choice(["fapu", "model"]), default="fapu", show_default=True,
              help="FaceDefTransform amplitude P×FAPU or P (D4).")
@click.option("--highlevel-amplitude", type=click.Choice(["raw", "unit"]), default="raw", show_default=True,
              help="Viseme/expression amplitudes 0..63 or 0..1 (D5).")
@click.option("--mirror", type=click.Choice(["off", "on", "lr", "io"]), default="off", show_default=True,
              help="Fill never-transmitted FAPs from left/right and inner/outer counterparts (D7).")
@click.option("--fapu", default=None,
              help="Explicit FAPU distances, e.g. ES0=69,IRISD0=16,ENS0=51,MNS0=30,MW0=50 (D1).")
@click.option("--face", default=None, help="DEF name of the Face node to use (D9).")
@click.option("--fit", type=click.Choice(["ignore", "error"]), default="ignore", show_default=True,
              help="A Face with FIT: warn and ignore it, or refuse it (D8).")
@click.option("--range-check", type=click.Choice(["default", "strict", "lenient"]), default="default",
              show_default=True, help="FAP value range checks (D10).")
@click.option("--v20-divisor", type=float, default=1.0, show_default=True,
              help="Divide low-level values of version-2.0 .fap files (20 = VREng; D14).")
@click.option("--strict-bifs", is_flag=True, help="FAP node fields: GPAC names only, no aliases (D17); BIFS node types "
              "enforced (D18).")
@click.option("--displacement-order", type=click.Choice(["vertex", "interval"]), default="vertex",
              show_default=True, help="FaceDefMesh displacements layout (D2).")
@click.option("--scene-format", type=click.Choice(["auto", "vrml", "bt"]), default="auto", show_default=True,
              help="Scene file syntax (D9).")
@click.option("--lenient", is_flag=True, help="Recoverable .fap problems become warnings (D14.10).")
@click.option("--chunk", type=click.IntRange(1), default=1024, show_default=True,
              help="Frames decoded per chunk (memory does not grow with the stream).")
@click.option("--no-exact", is_flag=True, help="Skip the morph-target form (npz only needs baked points).")
@click.option("--backend", type=click.Choice(["auto", "kernel", "numpy"]), default="auto", show_default=True,
              help="Batch geometry: the compiled kernel or numpy GEMMs (auto: the faster here, measured once "
                   "per machine: mpeg4fa bench --quick); same results.")
@click.option("--rig", type=click.Choice(["arkit"]), default=None,
              help="glb: exactly the rig's named morph targets (52 ARKit shapes baked from the tables) and their "
                   "weight animation (docs/rigs.md).")
@click.option("--map", "rig_map", type=click.Path(dir_okay=False), help="--rig: your own mapping TOML.")
@fba_read_options
@export_options(with_format=False)
@json_option
@click.option("--progress/--no-progress", "show_progress", default=True, help="Progress bar on stderr.")
@click.option("-q", "--quiet", is_flag=True, help="Do not print warnings.")
def decode(stream, model_path, output, fmt, unmasked, beyond, table_units, transform_units, highlevel_amplitude,
           mirror, fapu, face, fit, range_check, v20_divisor, strict_bifs, displacement_order, scene_format,
           lenient, chunk, no_exact, backend, rig, rig_map, alphabet_defaults, legacy_start_codes, bake, max_targets,
           usd_skel, audio, meters_per_unit, as_json, show_progress, quiet):
    """Decode STREAM (.fap, or an FBA bitstream recognised by its start code) on a face model and write meshes per
    frame (NPZ layout: docs/decoder.md).

    Without STREAM, the scene's FAP node is decoded as one frame (D17).
    """
    from ..animate import decode as decode_all, decode_iter
    from ..export import format_for, write
    from ..model import load_model, parse_fapu_option

    fmt_entry = format_for(output, fmt)
    if rig is not None:
        from ..rigs.cli_support import decode_rig

        decode_rig(stream, model_path, output, rig, rig_map, lenient=lenient, meters_per_unit=meters_per_unit,
                   as_json=as_json, quiet=quiet)
        return
    fapu_map = parse_fapu_option(fapu) if fapu else None
    model = load_model(model_path, face=face, fapu=fapu_map, displacement_order=displacement_order, fit=fit,
                       scene_format=scene_format, strict_bifs=strict_bifs)
    opts = dict(unmasked=unmasked, beyond=beyond, table_units=table_units, transform_units=transform_units,
                highlevel_amplitude=highlevel_amplitude, mirror=_mirror(mirror), range_check=range_check,
                strict_bifs=strict_bifs, backend=backend)
    diags = []
    ran: dict = {}          # what the decoder ran (issue 20): backend, kernel variant, streaming stores
    streaming = (stream is not None and fmt_entry.name == "npz" and unmasked != "interpolate"
                 and mirror == "off")
    fap_stream = None
    if stream is not None and not streaming:
        from ..fba.streams import read_stream

        fap_stream = read_stream(stream, lenient=lenient, range_check=range_check, v20_divisor=v20_divisor,
                                 alphabet_defaults=alphabet_defaults, legacy_start_codes=legacy_start_codes)
        diags += list(fap_stream.warnings)
    if fmt_entry.name == "npz":
        if streaming:
            from ..fba.streams import iter_stream

            source = iter_stream(stream, chunk, lenient=lenient, range_check=range_check, v20_divisor=v20_divisor,
                                 alphabet_defaults=alphabet_defaults, legacy_start_codes=legacy_start_codes)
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
