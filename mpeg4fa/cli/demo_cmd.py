"""``mpeg4fa demo``: the whole pipeline on the embedded default face model, with input the project makes.

text --espeak-ng--> audio + phoneme events --coarticulation--> FAP stream (+ visual prosody: nods,
     brows, blinks, gaze; --prosody)
     --decode (default model)--> NPZ, GLB, USD --render--> PNG frame, MP4 with sound, FAP contact sheet.
Without libespeak-ng the phoneme timings built in below are used and the video has no sound.
"""

from __future__ import annotations

import functools

import time
from pathlib import Path

import click
import numpy as np

from ._common import echo_json, json_option, output_option, progress_bar, progress_option, quiet_option
from ._decoding import decoding_options
from .prosody_cmd import personality, prosody_option

TEXT = "Hello! Welcome to mpeg4fa, the open MPEG-4 face :-)"
#: fallback phoneme timings (plain "phoneme start end" seconds, SAMPA-like labels) for "Hello, welcome."
FALLBACK_TIMINGS = """\
_ 0.00 0.10
h 0.10 0.16
@ 0.16 0.22
l 0.22 0.29
oU 0.29 0.45
_ 0.45 0.60
w 0.60 0.68
E 0.68 0.78
l 0.78 0.84
k 0.84 0.92
V 0.92 0.99
m 0.99 1.10
_ 1.10 1.40
"""


@click.command()
@output_option("Folder of the outputs.", dest="out_dir", required=False, folder=True, default="demo_out",
               show_default=True)
@click.option("--text", default=TEXT, show_default=True, help="What the face says.")
@click.option("--size", default=512, show_default=True, type=click.IntRange(16, 4096), help="Video size in pixels.")
@click.option("--no-video", is_flag=True, help="Skip the MP4 and the contact sheet.")
@prosody_option("on")
@decoding_options("decode")
@progress_option
@json_option
@quiet_option
def demo(out_dir: str, text: str, size: int, no_video: bool, prosody: str, prosody_seed: int | None, decoding,
         show_progress: bool, as_json: bool, quiet: bool) -> None:
    """Run the whole pipeline on the default face model and print where the outputs are."""
    import mpeg4fa
    from ..errors import MissingDependencyError
    from ..export import write as export
    from ..fap import write_fap
    from ..prosody import apply_prosody, from_timings, utterance_prosody

    pers = personality(prosody)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, str] = {}
    notes: list[str] = []
    stages = 5 if no_video else 7
    with progress_bar(show_progress and not quiet, "demo") as bar:
        tick = (lambda k: bar(k, stages)) if bar is not None else (lambda k: None)
        t0 = time.perf_counter()
        fps = 25.0
        audio = None
        model = mpeg4fa.load_model(None)
        from ..quality import closure_calibration

        calibration = closure_calibration(model)  # closures hold on this model even under expressions
        try:
            from ..speech import say

            utt = say(text, fps=fps, calibration=calibration)
            stream = utt.stream
            events = functools.partial(utterance_prosody, utt)
            from ..speech.espeak import write_wav

            audio = out / "demo.wav"
            write_wav(audio, utt.speech.samples, utt.speech.sample_rate)
            written["audio"] = str(audio)
            notes.append(f"speech: espeak-ng, {utt.speech.duration:.2f} s")
        except MissingDependencyError as exc:
            from ..speech import lipsync, parse_timings

            timings = parse_timings(FALLBACK_TIMINGS, "<demo timings>")
            stream = lipsync(timings, fps=fps, calibration=calibration)
            events = functools.partial(from_timings, timings)
            notes.append(f"speech: built-in phoneme timings, no sound ({exc.message})")
        if pers is not None:
            plan = apply_prosody(stream, events(), pers, prosody_seed)
            notes.append(f"prosody: {sum(m.kind != 'initial' for m in plan.movements)} head movements on "
                         f"{len(plan.primitives)} accents, {len(plan.blinks)} blinks ({pers.source})")
        tick(1)
        stream = stream.rounded(0)       # integer FAP values, as the standard's are (and as the file holds them)
        write_fap(stream, out / "demo.fap")
        written["fap"] = str(out / "demo.fap")
        tick(2)
        anim = mpeg4fa.decode(model, stream, **decoding.decode())
        tick(3)
        for key, name in (("npz", "demo.npz"), ("glb", "demo.glb"), ("usd", "demo.usdc")):
            opts = {"audio": str(audio)} if audio is not None and key != "npz" else {}
            export(anim, out / name, **opts)
            written[key] = str(out / name)
        tick(4)
        from ..render import contact_sheet, render_png, render_video

        mouth = int(np.argmax(stream.values[:, 2])) if stream.mask[:, 2].any() else 0
        render_png(anim, out / "frame.png", mouth, size=size, view="three-quarter")
        written["png"] = str(out / "frame.png")
        tick(5)
        if not no_video:
            render_video(anim, out / "demo.mp4", audio=audio, size=size)
            written["mp4"] = str(out / "demo.mp4")
            tick(6)
            contact_sheet(model, out / "sheet.png", decode_options=decoding.decode())
            written["sheet"] = str(out / "sheet.png")
    elapsed = time.perf_counter() - t0
    if as_json:
        echo_json({"outputs": written, "notes": notes, "frames": anim.n_frames, "seconds": elapsed})
        return
    click.echo(f"mpeg4fa demo: \"{text}\" on the default face model ({anim.n_frames} frames at {fps:g} fps)")
    for n in notes:
        click.echo(f"  {n}")
    width = max(len(k) for k in written)
    for key, path in written.items():
        click.echo(f"  {key.ljust(width)}  {path}")
    click.echo(f"done in {elapsed:.1f} s")
