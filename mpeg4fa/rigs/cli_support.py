"""``mpeg4fa decode STREAM -o face.glb --rig arkit`` (kept here so decode_cmd stays small)."""

from __future__ import annotations

from pathlib import Path

import click


def decode_rig(stream_path: str | None, model_path: str | None, output: str, rig_name: str,
               rig_map: str | None, *, lenient: bool, meters_per_unit: float | None, as_json: bool,
               quiet: bool) -> None:
    """Write the model with the rig's named morph targets and the stream's weights (docs/rigs.md)."""
    from ..cli._common import echo_json
    from ..errors import UnsupportedError
    from ..fba.streams import read_stream as read_fap   # .fap or an FBA bitstream (by its start code)
    from ..fap.stream import FapStream
    from ..model import load_model
    from . import load_rig, stream_to_curves
    from .glb import head_track, write_rig_glb
    from .solve import effective_faps

    if Path(output).suffix.lower() != ".glb":
        raise UnsupportedError(f"{output}: --rig writes .glb files")
    model = load_model(model_path)
    stream = read_fap(stream_path, lenient=lenient) if stream_path else FapStream.empty(1)
    rig = load_rig(rig_name, rig_map)
    curves = stream_to_curves(stream, rig)
    head = head_track(model, effective_faps(stream), stream.frame_numbers, stream.fps)
    write_rig_glb(model, rig, curves, output, head=head, meters_per_unit=meters_per_unit)
    diags = list(stream.warnings)
    if not quiet:
        for d in diags:
            click.echo(str(d), err=True)
    size = Path(output).stat().st_size
    if as_json:
        echo_json({"format": "glb", "rig": rig_name, "files": [{"path": output, "bytes": size}], "bytes": size,
                   "frames": stream.n_frames, "targets": len(rig.shapes), "warnings": [str(d) for d in diags]})
    elif not quiet:
        click.echo(f"wrote 1 file, {size / 1e6:.2f} MB (glb, {rig_name} rig: {len(rig.shapes)} targets)", err=True)
