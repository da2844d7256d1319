"""``mpeg4fa pfap send|recv``: phonemes and FAPs over RTP/UDP (docs/pfap.md)."""

from __future__ import annotations

import os

import click

from ._common import _grammar, echo_json, json_option, lang_option, output_option, quiet_option


class _Address(click.ParamType):
    name = "HOST:PORT"

    def convert(self, value, param, ctx):
        from ..pfap.net import parse_address

        try:
            return parse_address(value)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


@click.group("pfap")
def pfap() -> None:
    """PFAP: stream phonemes and FAPs over RTP (UDP) with loss recovery, and receive them as a FAP stream."""


@pfap.command("send")
@click.argument("input_", metavar="TEXT|STREAM")
@click.option("--to", "to", required=True, type=_Address(), help="Receiver address HOST:PORT.")
@lang_option("Language (espeak-ng voice / phoneme set) of TEXT.")
@click.option("--rate", type=click.IntRange(80, 450), default=175, show_default=True, help="Words per minute.")
@click.option("--prosody", type=click.Choice(["lite", "full", "none"]), default="lite", show_default=True,
              help="Visual prosody sent with TEXT: head and blinks (lite), also brows (full), none.")
@click.option("--prosody-seed", type=int, default=0, show_default=True, help="Seed of the visual prosody.")
@click.option("--window", "window_ms", type=click.IntRange(20, 2550), default=1000, show_default=True,
              help="Milliseconds of content per packet.")
@click.option("--depth", type=click.IntRange(0, 15), default=1, show_default=True,
              help="Dynamic recovery: repeat the FAPs of the previous N packets (0: off).")
@click.option("--recover", type=click.Choice(["expressions", "all"]), default="expressions", show_default=True,
              help="Which FAPs dynamic recovery repeats.")
@click.option("--complete-every", type=click.IntRange(0, 1000), default=4, show_default=True,
              help="Every Nth packet carries complete recovery (0: never).")
@click.option("--payload-type", type=click.IntRange(96, 127), default=96, show_default=True,
              help="Dynamic RTP payload type.")
@click.option("--lead", type=click.FloatRange(0, 10), default=0.3, show_default=True,
              help="Send each packet this many seconds before its media time.")
@click.option("--realtime/--no-realtime", default=True, show_default=True,
              help="Pace the packets in real time (off: send them all at once).")
@click.option("--tolerance", type=click.FloatRange(0), default=0.5, show_default=True,
              help="STREAM: keyframe tolerance in FAP units.")
@json_option
@quiet_option
def send(input_, to, lang, rate, prosody, prosody_seed, window_ms, depth, recover, complete_every, payload_type,
         lead, realtime, tolerance, as_json, quiet):
    """Send TEXT (spoken by espeak-ng: phonemes, emoticons, visual prosody) or a STREAM file (.fap / .fba)
    as PFAP packets to HOST:PORT, paced in real time."""
    from ..pfap import packetize, script_from_stream, script_from_text, send_packets

    notes: list[str] = []
    if os.path.isfile(input_):
        from ..fba.streams import read_stream

        script, notes = script_from_stream(read_stream(input_), tolerance=tolerance)
        kind = "stream"
    else:
        script = script_from_text(input_, lang=lang, rate=rate, prosody=prosody, seed=prosody_seed).script
        kind = "text"
    packets = packetize(script, window_ms=window_ms, depth=depth, complete_every=complete_every,
                        payload_type=payload_type, recover=recover)
    for n in notes:
        click.echo(f"{input_}: warning: {n}", err=True)
    try:
        rep = send_packets(packets, to, lead=lead, realtime=realtime, media_s=script.duration_ms / 1000.0)
    except KeyboardInterrupt:
        raise click.Abort() from None
    summary = {"input": kind, "to": f"{to[0]}:{to[1]}", "packets": rep.packets, "bytes": rep.bytes,
               "media_s": round(rep.media_s, 3), "bit_rate_bps": round(rep.bit_rate, 1),
               "phonemes": len(script.phonemes), "fap_events": len(script.faps)}
    if as_json:
        echo_json(summary)
    elif not quiet:
        click.echo(f"sent {rep.packets} packets ({rep.bytes} bytes) to {summary['to']}: {len(script.phonemes)} "
                   f"phonemes, {len(script.faps)} FAP events, {rep.bit_rate:.0f} bit/s over {rep.media_s:.2f} s")


#: the function of ``mpeg4fa serve`` that ``recv --serve`` calls: ``serve_receiver(rx, host, port, duration=,
#: count=, idle=)`` streams ``rx.aframes()`` / ``rx.frames()`` to the pages and returns when a stop condition
#: holds (or on KeyboardInterrupt); ``rx`` keeps everything it received for ``-o``.
SERVE_HOOK = ("mpeg4fa.live", "serve_receiver")


def _serve_hook():
    import importlib

    mod_name, attr = SERVE_HOOK
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError:
        raise click.UsageError(f"--serve needs {mod_name} ('mpeg4fa serve'), which this build does not have") from None
    fn = getattr(mod, attr, None)
    if fn is None:
        raise click.UsageError(f"--serve needs {mod_name}.{attr}, which this build does not have")
    return fn


@pfap.command("recv")
@_grammar("port", "--port", "port", type=click.IntRange(0, 65535), required=True,
          help="UDP port to listen on (0: a free one, printed).")
@_grammar("host", "--host", "host", default="127.0.0.1", show_default=True, help="Address to bind.")
@output_option("Write what was received as a FAP stream (.fap, or .fba for a bitstream).", required=False)
@click.option("--serve", "serve", default=None, metavar="HOST:PORT",
              help="Also stream the frames to web pages (needs the 'mpeg4fa serve' module).")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=25.0, show_default=True)
@lang_option("Phoneme set of the local coarticulation.")
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Stop after this many seconds.")
@click.option("--count", type=click.IntRange(min=1), default=None, help="Stop after this many packets.")
@click.option("--idle", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Stop when no packet came for this many seconds (after the first).")
@click.option("--payload-type", type=click.IntRange(96, 127), default=None,
              help="Accept only this dynamic payload type (default: any 96..127).")
@json_option
@quiet_option
def recv(port, host, output, serve, fps, lang, duration, count, idle, payload_type, as_json, quiet):
    """Receive PFAP packets on a UDP port (127.0.0.1 by default), run the coarticulation locally and keep
    the expression state across packet loss; write the result with -o.  Stops on Ctrl-C, --duration,
    --count or --idle."""
    from ..pfap import PfapReceiver

    hook = None
    if serve is not None:
        hook = _serve_hook()
        try:
            serve = _Address().convert(serve, None, None)
        except click.BadParameter as exc:
            raise click.BadParameter(exc.message, param_hint="'--serve'") from None
    if output is None and serve is None and duration is None and count is None and idle is None:
        raise click.UsageError("give -o/--output, or a stop condition (--duration, --count, --idle)")
    rx = PfapReceiver(host, port, fps=fps, lang=lang, payload_type=payload_type)
    if not quiet:
        click.echo(f"listening on {host}:{rx.address[1]}", err=True)   # stderr, flushed: the port is bound now
    try:
        try:
            if hook is not None:
                hook(rx, serve[0], serve[1], duration=duration, count=count, idle=idle)
            else:
                rx.collect(duration=duration, count=count, idle=idle)
        except KeyboardInterrupt:
            pass
        stats = rx.stats
        if output is not None:
            if stats["packets"] == 0:
                from ..errors import ValidationError

                raise ValidationError(f"nothing written: no PFAP packets were received on {host}:{port}",
                                      source=output)
            from ..fba.streams import write_stream

            write_stream(rx.to_stream().rounded(), output)
    finally:
        rx.close()
    if as_json:
        echo_json(stats)
    elif not quiet:
        bad = ", ".join(f"{k[4:]} {v}" for k, v in sorted(stats.items()) if k.startswith("bad_"))
        click.echo(f"received {stats['packets']} packets ({stats['bytes']} bytes), {stats['lost']} lost, "
                   f"{stats['recovered_packets']} recovered, {stats['bad']} bad{' (' + bad + ')' if bad else ''}"
                   + (f"; wrote {output}" if output else ""))
