"""``mpeg4fa info FILE``: summarise a scene (.wrl, .wrl.gz, .bt) or a FAP stream (.fap).

Bad input: the positioned error on stderr and exit status 2 (via ``mpeg4fa.cli.main``).
"""

from __future__ import annotations

import click

from ._common import InputPath, deprecated_alias, echo_json, json_option, quiet_option
from ._decoding import decoding_options


def _fap_info(path: str, as_json: bool, read_opts: dict) -> None:
    from ..errors import UnsupportedError

    try:
        from .. import fap as fap_mod

        describe = fap_mod.describe
        describe_text = fap_mod.describe_text
        chunks = fap_mod.iter_fap
    except (ImportError, AttributeError):
        raise UnsupportedError(".fap files are not supported by this build (mpeg4fa.fap.describe missing)") \
            from None
    read_opts = {k: v for k, v in read_opts.items() if k in ("lenient", "range_check", "v20_divisor")}
    d = describe(chunks(path, chunk=8192, **read_opts))    # streamed: memory bounded by the chunk, whatever the file size
    if as_json:
        echo_json(d)
    else:
        click.echo(describe_text(d))


@click.command("info")
@click.argument("path", type=InputPath())
@deprecated_alias("--format", "scene_format", metavar="auto|vrml|bt")
@decoding_options("scene", "stream")
@json_option
@quiet_option
def info(path: str, decoding, as_json: bool, quiet: bool) -> None:
    """Summarise PATH: meshes (vertices, faces), DEF names, Transforms, FDP feature points, FaceDefTables per
    FAP and warnings; a .fap file gets the FAP stream summary, an FBA bitstream (recognised by its start code)
    that summary plus planes, intra planes, quantisation and bit rate."""
    from ..fba.streams import sniff

    if sniff(path):
        from ..fba.streams import describe_fba, describe_fba_text

        d = describe_fba(path, alphabet_defaults=decoding.get("alphabet_defaults"),
                         legacy_start_codes=decoding.get("legacy_start_codes"))
        echo_json(d) if as_json else click.echo(describe_fba_text(d))
        return
    if path.lower().endswith(".fap"):
        _fap_info(path, as_json, decoding.stream())
        return
    from ..scene import load
    from ..scene.summary import summary, summary_text

    d = summary(load(path, format=decoding.get("scene_format"), strict_bifs=decoding.get("strict_bifs")))
    if not d["nodes"] and not d["protos"]:
        from ..errors import ValidationError

        raise ValidationError("the scene is empty: no nodes (is this the right file?)", source=path)
    if as_json:
        echo_json(d)
    else:
        click.echo(summary_text(d))
