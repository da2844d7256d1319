"""``mpeg4fa serve [STREAM...] [--audio A.wav] [-m face.wrl] [--host H] [--port P] [--duration S]``: the live
server (docs/live.md): the page on http://HOST:PORT/ and the FAP frames on ws://HOST:PORT/ws."""

from __future__ import annotations

import click

from ._common import InputPath, host_port_options, lang_option, model_option, quiet_option


@click.command("serve")
@click.argument("streams", nargs=-1, type=InputPath())
@model_option()
@click.option("--audio", type=InputPath(),
              help="PCM WAV played with the first STREAM (its time 0 = the stream's time 0).")
@host_port_options(8765)
@lang_option("Language of the text typed in the page.")
@click.option("--text/--no-text", default=True, show_default=True, help="Speak text sent by the page (espeak-ng).")
@click.option("--prosody/--no-prosody", default=True, show_default=True,
              help="Visual prosody (nods, brows, blinks) on spoken text.")
@click.option("--max-targets", type=click.IntRange(min=1), default=64, show_default=True,
              help="Most morph targets per mesh in the page's GLB.")
@click.option("--pfap", "pfap_port", type=click.IntRange(0, 65535), default=None,
              help="Also receive PFAP RTP on this UDP port (same --host) and stream it as channel 'pfap'.")
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Stop after this many seconds (default: until Ctrl-C or SIGTERM).")
@click.option("--title", default="mpeg4fa live", show_default=True, help="Page title.")
@quiet_option
def serve(streams, model_path, audio, host, port, lang, text, prosody, max_targets, pfap_port, duration, title,
          quiet):
    """Serve the live player page and stream FAP frames to it (and to any WebSocket client) at their frame
    rate: STREAMs (.fap/.fba) on request, text typed in the page spoken with its face and voice."""
    import asyncio
    import sys

    from ..live import build_server
    from ..web import vendor_dir

    vendor_dir()                                      # one line when this build has no three.js
    if audio is not None and not streams:
        raise click.UsageError("--audio goes with a STREAM")
    channels = []
    if pfap_port is not None:
        try:
            from ..pfap import PfapReceiver
        except ModuleNotFoundError:
            raise click.UsageError("--pfap needs mpeg4fa.pfap, which this build does not have") from None
        from ..live import PfapSource

        try:
            channels.append(PfapSource(PfapReceiver(host, pfap_port, lang=lang), "pfap"))
        except OSError as exc:
            raise click.UsageError(f"--pfap {pfap_port}: cannot listen on UDP {host}:{pfap_port}: "
                                   f"{exc.strerror or exc}") from None
    server = build_server(model_path, list(streams), audio, text=text, prosody=prosody, max_targets=max_targets,
                          title=title, lang=lang, channels=channels)

    def ready(s):
        if not quiet:
            pf = "" if not channels else f", PFAP on udp {host}:{channels[0].receiver.address[1]} as channel 'pfap'"
            click.echo(f"serving the live player on {s.url} (WebSocket ws://{s.host}:{s.port}/ws; "
                       f"{len(s.streams)} stream(s), text {'on' if text else 'off'}{pf}; Ctrl-C to stop)", err=True)
            sys.stderr.flush()

    asyncio.run(server.run(host, port, duration, ready))
    if not quiet:
        st = server.stats.as_dict()
        click.echo(f"stopped: {st['peak_clients']} client(s) at most, {st['frames_sent']} frames sent, "
                   f"send lateness p99 {st['late_ms_p99']} ms", err=True)
