"""PlayMail: a text message with emoticons -> an MP4 message with the talking face and its voice, plus an
HTML card that plays it (the paper's PlayMail service, §VII).

    python examples/playmail/playmail.py "Hi Anna :-) see you at eight!" -o message.mp4

The message goes through mpeg4fa's say pipeline: emoticons become FAP 2 expressions at their word, espeak-ng
speaks the text, coarticulation makes the lip FAPs, visual prosody adds nods, brows and blinks, the default
face is decoded and rendered headless (EGL) with the sound muxed in.  ``TEXT`` may also be ``@FILE``.
"""

from __future__ import annotations

import argparse
import html
import os
import sys
import tempfile
from pathlib import Path


def make_message(text: str, output: Path, size: int = 256, lang: str = "en", seed: int = 0) -> dict:
    """Write ``output`` (.mp4) and ``output``.html; returns a summary (frames, seconds, emoticons)."""
    from mpeg4fa.animate import decode
    from mpeg4fa.model import load_model
    from mpeg4fa.prosody import apply_prosody, utterance_prosody
    from mpeg4fa.render import render_video
    from mpeg4fa.speech.espeak import write_wav
    from mpeg4fa.speech.say import emoticons_to_ssml, say

    _, emoticons = emoticons_to_ssml(text)
    u = say(text, lang=lang, fps=25.0)
    apply_prosody(u.stream, utterance_prosody(u, lang), None, seed)
    anim = decode(load_model(None), u.stream, exact=False)
    fd, wav = tempfile.mkstemp(suffix=".wav", dir=str(output.parent))
    os.close(fd)
    try:
        write_wav(wav, u.speech.samples, u.speech.sample_rate)
        render_video(anim, output, audio=wav, size=size)
    finally:
        Path(wav).unlink(missing_ok=True)
    card = output.with_suffix(".html")
    card.write_text(f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>PlayMail</title></head>
<body style="font-family: system-ui, sans-serif; max-width: 40em; margin: 2em auto">
<h1>PlayMail</h1>
<video src="{html.escape(output.name)}" controls width="{size}" height="{size}"></video>
<p>{html.escape(text)}</p>
</body></html>
""", encoding="utf-8")
    return {"mp4": str(output), "html": str(card), "frames": int(u.stream.n_frames),
            "seconds": round(u.speech.duration, 2), "emoticons": emoticons}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Text with emoticons -> a talking-face MP4 message.")
    ap.add_argument("text", help="the message, or @FILE to read it from a file")
    ap.add_argument("-o", "--output", type=Path, default=Path("message.mp4"))
    ap.add_argument("--size", type=int, default=256, help="video size in pixels (even)")
    ap.add_argument("--lang", default="en")
    args = ap.parse_args(argv)
    text = Path(args.text[1:]).read_text(encoding="utf-8") if args.text.startswith("@") else args.text
    if not text.strip() or args.output.suffix.lower() != ".mp4" or args.size % 2:
        print(f"{args.output}: error: give a non-empty text, an .mp4 output and an even size", file=sys.stderr)
        return 2
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    info = make_message(text, args.output, args.size, args.lang)
    print(f"wrote {info['mp4']} and {info['html']}: {info['frames']} frames, {info['seconds']} s, "
          f"emoticons {' '.join(info['emoticons']) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
