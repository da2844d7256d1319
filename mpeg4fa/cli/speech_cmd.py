"""``mpeg4fa lipsync``, ``mpeg4fa say`` and ``mpeg4fa quality``: thin wrappers over mpeg4fa.speech and
mpeg4fa.quality."""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import click

from ..errors import ExportError, ValidationError
from ._common import (InputPath, decimals_option, deprecated_alias, echo_json, finish_stream, json_option,
                      lang_option, model_option, output_option, progress_option, quiet_option)
from ._decoding import decoding_options
from .prosody_cmd import personality, prosody_option

_FORMATS = ["auto", "plain", "pho", "textgrid", "espeak", "polly", "azure"]
_ALPHABETS = ["auto", "ipa", "espeak", "sampa", "arpabet"]
_fps_option = click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=25.0, show_default=True,
                           help="Output frame rate.")
_lang_option = lang_option("Language: en, es (hand-written phoneme sets) or any espeak-ng language or voice (fr, "
                           "de, ru, cmn, ...: phonemes derived from IPA).")


def _timing_options(f):
    f = click.option("--tier", default=None, help="TextGrid phone tier name (default: phones/phone/...).")(f)
    f = click.option("--alphabet", type=click.Choice(_ALPHABETS), default=None,
                     help="Alphabet of the labels (default: the format's own; plain/TextGrid: detected).")(f)
    f = click.option("--timing-format", "fmt", type=click.Choice(_FORMATS), default="auto", show_default=True,
                     help="Timing file format, an input syntax (auto: by suffix and content).")(f)
    return deprecated_alias("--format", "fmt", metavar="FORMAT")(f)


def _read(path, fmt, alphabet, tier):
    from ..speech import read_timings

    return read_timings(path, format=fmt, alphabet=None if alphabet in (None, "auto") else alphabet, tier=tier)


def _calibrated(model_path, model_kw: dict | None = None):
    """(model, {"calibration": ...}) for closing the lips on that model's mesh."""
    from ..model import load_model
    from ..quality import closure_calibration

    model = load_model(model_path or None, **(model_kw or {}))
    return model, {"calibration": closure_calibration(model)}


def _summary(stream, timings) -> dict:
    return {"frames": stream.n_frames, "fps": stream.fps, "duration_s": stream.duration,
            "phonemes": len(timings), "faps": [i + 1 for i in range(68) if stream.mask[:, i].any()]}


@click.command("lipsync")
@click.argument("timings", metavar="TIMINGS|AUDIO", type=InputPath())
@output_option("Output .fap file (or an FBA bitstream for a .fba suffix).")
@_fps_option
@_lang_option
@_timing_options
@model_option("Calibrate the lip closure on this face model (jaw compensation, neutral lip gap).")
@click.option("--visemes", is_flag=True, help="Also write FAP 1 viseme pairs (for viseme-table models).")
@click.option("--transcript", default=None, help="Audio in: the words spoken (text or a text file): forced "
              "alignment.  Without it: phoneme recognition (English) or the acoustic fallback.")
@click.option("--method", type=click.Choice(["auto", "pocketsphinx", "espeak", "recognise", "fallback"]),
              default="auto", show_default=True, help="Audio in: how the phonemes are found.")
@click.option("--min-confidence", type=click.FloatRange(0, 1), default=0.2, show_default=True,
              help="Audio in: alignment confidence below which the transcript is refused.")
@prosody_option("off")
@decimals_option
@decoding_options("scene", "model")
@progress_option
@json_option
@quiet_option
def lipsync(timings, output, fps, lang, fmt, alphabet, tier, model_path, visemes, transcript, method,
            min_confidence, prosody, prosody_seed, decimals, decoding, show_progress, as_json, quiet):
    """Phoneme timings (plain, .pho, TextGrid, espeak/Polly/Azure JSON) or speech audio (WAV, FLAC, OGG,
    MP3) -> low-level FAP stream (.fap, or .fba: an FBA bitstream)."""
    from ..fba.streams import write_stream
    from ..speech import lipsync as run
    from ..speech.audio import is_audio_path

    pers = personality(prosody)
    extra = {}
    if is_audio_path(timings) and fmt == "auto":
        from ..speech.recognize import audio_timings

        found = audio_timings(timings, transcript=transcript, lang=lang, method=method,
                              min_confidence=min_confidence)
        for d in ([] if quiet else found.diagnostics):
            click.echo(str(d), err=True)
        t, lang = found.timings, found.pset
        extra = {"method": found.method, "confidence": found.confidence, "audio_s": found.audio_duration,
                 "analysis_s": round(found.seconds, 3)}
    else:
        if transcript is not None:
            raise click.BadParameter("--transcript needs an audio input", param_hint="--transcript")
        t = _read(timings, fmt, alphabet, tier)
    if not t.labels:
        raise ValidationError("no phonemes: the timing file is empty (nothing to animate)", source=timings)
    cal = _calibrated(model_path, decoding.model())[1] if model_path else {}
    stream = run(t, fps=fps, lang=lang, visemes=visemes, **cal)
    if pers is not None:
        from ..prosody import apply_prosody, from_timings

        apply_prosody(stream, from_timings(t, lang=lang), pers, prosody_seed)
    stream = finish_stream(stream, decimals)
    write_stream(stream, output)     # .fba suffix: FBA bitstream (D15)
    info = _summary(stream, t) | {"output": output} | extra
    if as_json:
        echo_json(info)
    else:
        click.echo(f"{output}: {info['frames']} frames at {fps:g} fps ({info['duration_s']:.2f} s, "
                   f"{info['phonemes']} phonemes, FAPs {','.join(map(str, info['faps']))})")


@click.command("say")
@click.argument("text")
@output_option("Output .mp4 (rendered with audio), .fap, .fba (FBA bitstream) or .wav (stream + audio files "
               "are written).")
@lang_option("Language or espeak-ng voice: en, es, fr, de, ru, en-gb, es-419, ...")
@deprecated_alias("--voice", "lang")
@_fps_option
@click.option("--rate", type=click.IntRange(80, 450), default=175, show_default=True, help="Words per minute.")
@model_option("Face model for .mp4 (default: the embedded default model); the lip closure is calibrated on it "
              "(jaw compensation, neutral lip gap).")
@click.option("--size", type=click.IntRange(16, 4096), default=512, show_default=True,
              help="Video size in pixels (.mp4; even).")
@prosody_option("on")
@decimals_option
@decoding_options("scene", "model", "decode")
@progress_option
@json_option
@quiet_option
def say(text, output, lang, fps, rate, model_path, size, prosody, prosody_seed, decimals, decoding, show_progress,
        as_json, quiet):
    """Text -> espeak-ng speech + phoneme events -> coarticulation -> FAP stream -> talking face.

    Emoticons :-) :-( ;-) :-D :-O become FAP 2 expression bookmarks at their word."""
    from ..fba.streams import write_stream
    from ..speech.espeak import write_wav
    from ..speech.say import say as run

    out = Path(output)
    ext = out.suffix.lower()
    if ext not in (".mp4", ".fap", ".fba", ".wav"):
        raise click.BadParameter(f"output must end in .mp4, .fap, .fba or .wav, not {ext or 'nothing'!r}",
                                 param_hint="-o/--output")
    if not text.strip():
        raise click.BadParameter("the text is empty: nothing to say", param_hint="TEXT")
    if ext == ".mp4" and size % 2:
        raise click.BadParameter(f"{size} is odd: H.264 needs an even size", param_hint="--size")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise ExportError(f"{out}: folder {folder} does not exist")
    voice = lang or "en"
    from ..speech.say import voice_and_language

    voice_and_language(voice)               # an unknown language fails before any model work
    pers = personality(prosody)
    model, cal = None, {}
    if ext == ".mp4" or model_path:
        model, cal = _calibrated(model_path, decoding.model())
    u = run(text, lang=voice, fps=fps, rate=rate, **cal)
    if pers is not None:
        from ..prosody import apply_prosody, utterance_prosody

        apply_prosody(u.stream, utterance_prosody(u, voice), pers, prosody_seed)
    u.stream = finish_stream(u.stream, decimals)
    written = []
    if ext in (".fap", ".fba", ".wav"):
        fap_p, wav_p = out.with_suffix(".fba" if ext == ".fba" else ".fap"), out.with_suffix(".wav")
        write_wav(wav_p, u.speech.samples, u.speech.sample_rate)
        write_stream(u.stream, fap_p)
        written = [str(fap_p), str(wav_p)]
    else:
        from ..animate import decode
        from ..render import render_video
        from ._common import progress_bar

        anim = decode(model, u.stream, exact=False, **decoding.decode())
        try:
            fd, tmp = tempfile.mkstemp(suffix=".wav", prefix=".say-", dir=str(folder))
        except OSError as exc:
            raise ExportError(f"{out}: cannot write: {exc.strerror or exc}") from None
        os.close(fd)
        try:
            write_wav(tmp, u.speech.samples, u.speech.sample_rate)
            with progress_bar(show_progress and not quiet, "rendering") as bar:
                render_video(anim, out, audio=tmp, size=size, progress=bar)
        finally:
            Path(tmp).unlink(missing_ok=True)
        written = [str(out)]
    info = _summary(u.stream, u.speech.timings) | {"outputs": written, "voice": voice,
                                                   "audio_s": u.speech.duration,
                                                   "expressions": int((u.stream.expression[:, 1] > 0).any())}
    if as_json:
        echo_json(info)
    else:
        click.echo(f"{', '.join(written)}: {info['frames']} frames at {fps:g} fps, {u.speech.duration:.2f} s of "
                   f"speech, {info['phonemes']} phonemes")


def _fmt_share(d: dict) -> str:
    if not d["count"]:
        return "n/a (none)"
    return f"{d['ok']}/{d['count']} ({100 * d['share']:.0f} %)"


@click.command("quality")
@click.argument("stream", type=InputPath())
@click.option("--timings", "timings_path", required=True, type=InputPath(),
              help="The phoneme timings the stream was made from.")
@_lang_option
@_timing_options
@click.option("--closure-bound", type=float, default=None,
              help="Inner-lip gap (MNS units) counted as closed (default: the phoneme set's, 20).")
@click.option("--mesh", "mesh_model", is_flag=False, flag_value="", default=None,
              help="Also measure closure on a decoded model (path; empty = the default model).")
@model_option("Also measure closure on this decoded face model (as --mesh PATH).")
@click.option("--strict", is_flag=True, help="Exit 1 when any bilabial or rounded vowel fails or a FAP is "
              "outside its range.")
@decoding_options("scene", "model", "stream")
@json_option
@quiet_option
def quality(stream, timings_path, lang, fmt, alphabet, tier, closure_bound, mesh_model, model_path, strict, decoding,
            as_json, quiet):
    """Lip-sync measures of a FAP stream: bilabial closure, rounded-vowel protrusion, labiodental tuck,
    turning points and jerk of the mouth opening."""
    from ..fba.streams import read_stream
    from ..quality import lipsync_quality, mesh_quality

    if model_path is not None:
        if mesh_model:
            raise click.UsageError("give the model once: -m/--model or --mesh PATH")
        mesh_model = model_path
    s = read_stream(stream, **decoding.stream())
    t = _read(timings_path, fmt, alphabet, tier)
    q = lipsync_quality(s, t, lang=lang, closure_bound=closure_bound)
    if mesh_model is not None:
        from ..model import load_model

        q["mesh"] = mesh_quality(load_model(mesh_model or None, **decoding.model()), s, t, lang=lang,
                                 closure_bound=closure_bound)
    if as_json:
        echo_json(_jsonable(q))
    else:
        click.echo(f"{stream}: {q['frames']} frames at {q['fps']:g} fps ({q['duration_s']:.2f} s)")
        click.echo(f"  bilabial closure   {_fmt_share(q['bilabial'])}   (gap <= {q['bounds']['closure_bound_mns']:g} MNS)")
        click.echo(f"  rounded protrusion {_fmt_share(q['rounded'])}   (FAP 17 >= {q['bounds']['protrusion_bound_mns']:g} MNS)")
        click.echo(f"  labiodental tuck   {_fmt_share(q['labiodental'])}")
        click.echo(f"  turning points     {q['turning_points']} ({q['turning_points_per_s']:.1f}/s)")
        click.echo(f"  jerk               rms {q['jerk_rms']:.3g}, max {q['jerk_max']:.3g} MNS/s^3")
        if "mesh" in q:
            click.echo(f"  mesh closure       {_fmt_share(q['mesh'])}   (gap <= {q['mesh']['bound_model_units']:.4g} model units)")
        for key in ("bilabial", "rounded", "labiodental"):
            for f in q[key]["failures"]:
                click.echo(f"  {key} miss: {f['label']!r} {f['start']:.3f}-{f['end']:.3f} s (value {f['value']:.1f})")
        for r in q["range_violations"]:
            click.echo(f"  FAP {r['fap']} outside {r['range']} in {r['count']} frames")
    if strict and (q["bilabial"]["failures"] or q["rounded"]["failures"] or q["range_violations"]):
        raise click.exceptions.Exit(1)


def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_jsonable(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o
