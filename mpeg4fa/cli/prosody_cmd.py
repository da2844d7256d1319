"""``mpeg4fa prosody``: the visual-prosody layer alone (head, brows, blinks, gaze) from events, text or audio;
and the ``--prosody on|off|FILE`` option that ``lipsync``, ``say`` and ``demo`` share."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import OutputPath, deprecated_alias, echo_json, json_option, lang_option, output_option, quiet_option

_AUDIO = (".wav", ".aif", ".aiff", ".flac", ".mp3", ".ogg")
_TIMINGS = (".textgrid", ".pho", ".lab")


def prosody_option(default: str):
    """``--prosody on|off|FILE``: visual prosody from the default personality, none, or a personality file
    (or a shipped name); ``--prosody-seed N``."""
    def deco(f):
        f = click.option("--prosody-seed", "prosody_seed", type=int, default=None,
                         help="Seed of the visual prosody (default: the personality's).")(f)
        return click.option("--prosody", "prosody", default=default, show_default=True, metavar="on|off|FILE",
                            help="Head nods, brow raises, blinks and gaze with the speech: 'on' (the default "
                            "personality), 'off', or a personality TOML file.")(f)
    return deco


def personality(value):
    """The personality named by ``--prosody`` (None for off); a bad file raises a positioned error."""
    from ..prosody import prosody_personality

    return prosody_personality(value)


def _kind(path: str, forced: str) -> str:
    if forced != "auto":
        return forced
    p = Path(path)
    if not p.is_file():
        if " " not in path.strip() and p.suffix.lower() in _AUDIO + _TIMINGS + (".json", ".txt"):
            raise click.BadParameter(f"{path}: no such file (text to speak has no file suffix)",
                                     param_hint="INPUT")
        return "text"
    suf = p.suffix.lower()
    if suf in _AUDIO:
        return "audio"
    if suf in _TIMINGS:
        return "timings"
    if suf == ".json":
        head = p.read_text(encoding="utf-8", errors="replace")[:4096]
        return "events" if "mpeg4fa-prosody" in head or '"events"' in head else "timings"
    if suf == ".txt":
        from ..errors import ParseError
        from ..speech import read_timings

        try:
            read_timings(p, format="plain")
            return "timings"
        except ParseError:
            return "textfile"
    return "timings"


@click.command("prosody")
@click.argument("input_", metavar="INPUT")
@output_option("Output .fap (the prosody layer alone) or .json (the events).")
@click.option("--from", "source", type=click.Choice(["auto", "events", "text", "textfile", "audio", "timings"]),
              default="auto", show_default=True,
              help="What INPUT is (auto: .json events, audio by suffix, timings files, a .txt of text, "
              "else the text itself).")
@click.option("--personality", "pers_path", default=None, help="Personality TOML (default: the paper's "
              "Table 2 speaker, facedefs/prosody/default.toml).")
@click.option("--seed", type=int, default=None, help="Random seed (default: the personality's).")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=25.0, show_default=True)
@lang_option("Language: the espeak-ng voice for text input, the phoneme set for timings input (en, es, fr, "
             "de, ...).")
@deprecated_alias("--voice", "lang")
@click.option("--events", "events_out", default=None, type=OutputPath(dir_okay=False),
              help="Also write the prosodic events (JSON).")
@json_option
@quiet_option
def prosody(input_, output, source, pers_path, seed, fps, lang, events_out, as_json, quiet):
    """Prosodic events (accents, boundaries, question ends, pauses) -> head nods, brow raises, blinks and
    gaze (FAPs 19-26, 31-38, 48-50).  INPUT: events.json, text (or a .txt file), audio, or phoneme timings."""
    from ..fap import write_fap
    from ..prosody import from_timings, generate, load_personality, read_events, write_events

    voice = lang
    pers = load_personality(pers_path)
    kind = _kind(input_, source)
    if kind in ("events", "audio", "timings", "textfile") and not Path(input_).is_file():
        raise click.BadParameter(f"{input_}: no such file", param_hint="INPUT")
    if kind == "events":
        ev = read_events(input_)
    elif kind == "audio":
        from ..prosody.audio import from_audio

        ev = from_audio(input_)
    elif kind == "timings":
        from ..speech import read_timings

        ev = from_timings(read_timings(input_), lang=lang)
    else:
        from ..prosody import utterance_prosody
        from ..speech.say import say

        text = Path(input_).read_text(encoding="utf-8") if kind == "textfile" else input_
        ev = utterance_prosody(say(text, voice=voice, fps=fps), voice)
    if events_out:
        write_events(ev, events_out)
    stream, pl = generate(ev, pers, fps=fps, seed=seed)
    if output.lower().endswith(".json"):
        write_events(ev, output)
    else:
        write_fap(stream, output)
    counts = {k: sum(e.type == k for e in ev.events) for k in ("accent", "boundary", "question_end", "pause")}
    prims = {k: pl.primitives.count(k) for k in ("nod", "overshoot", "swing", "none")}
    info = {"output": output, "input": kind, "frames": stream.n_frames, "fps": fps, "duration_s": ev.duration,
            "events": counts, "primitives": prims, "initial_movements": len(pl.initials),
            "blinks": len(pl.blinks), "personality": pers.source}
    if as_json:
        echo_json(info)
    elif not quiet:
        click.echo(f"{output}: {stream.n_frames} frames at {fps:g} fps ({ev.duration:.2f} s), "
                   f"{counts['accent']} accents ({prims['nod']} nods, {prims['overshoot']} overshoots, "
                   f"{prims['swing']} swings), {len(pl.blinks)} blinks")
