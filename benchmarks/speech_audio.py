"""Lip sync from audio, measured where the truth is known: espeak-ng speech with its own phoneme events
(several voices, rates and languages, generated here), against the goals of issue 23:

- with a transcript: median phoneme-boundary error (goal ≤ 30 ms) — pocketsphinx forced alignment
  (English) and DTW against espeak-ng's rendering (every language);
- without: bilabial closure recall in English (goal ≥ 90 %) — pocketsphinx phoneme recognition alone and
  with the acoustic closures laid over it (the ``recognise`` method) — and the language-independent
  fallback's closure recall in every language;
- the real-time factor (analysis seconds / audio seconds) of each path, on this CPU.

The sentences here are not those the fallback's thresholds were tuned on.  The alignment renders the
transcript with the language's default voice (en: en-us); the test audio uses other voices and rates, so
the two signals differ in speaker and speed.

Run: ``.venv/bin/python benchmarks/speech_audio.py [--quick] [--matrix]`` (default run < 60 s on 2 cores;
``--matrix`` adds the language matrix on the default model's mesh, docs/languages.md).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from mpeg4fa.quality.alignment import boundary_errors, closure_recall  # noqa: E402
from mpeg4fa.speech import espeak, lipsync, load_phoneme_set  # noqa: E402
from mpeg4fa.speech.audio import Audio, resample  # noqa: E402
from mpeg4fa.speech.recognize import audio_timings, pocketsphinx_phones  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # benchmarks/_machine.py
from _machine import cpu_model  # noqa: E402
from _record import record  # noqa: E402

ENGLISH = [
    "Bob bought a big map of Memphis before the baby woke up.",
    "Maybe my brother will bring a bottle of pop to the bank.",
    "Pam and Paul played a simple game by the pool in May.",
    "The mob moved a million bamboo poles up the bumpy path.",
]
EN_VOICES = [("en-us", 175), ("en-gb-x-rp", 160), ("en-us-nyc", 190), ("en-gb-scotland", 150)]
OTHER = {
    "fr": "Mon père a mis une belle pomme bleue dans le panier.",
    "de": "Mein Bruder baut im Sommer ein Boot am blauen Meer.",
    "es": "Mi madre compró un pan y una manzana en el mercado.",
    "it": "Mio padre mangia pane e burro ogni mattina a Bologna.",
    "ru": "Мой брат пил молоко и ел бублик в парке.",
    "pt": "Minha mãe comprou um bom pão e maçãs no mercado.",
}


def to_audio(sp) -> Audio:
    y = resample(sp.samples.astype(np.float32) / 32768.0, sp.sample_rate, 16000)
    return Audio(y, 16000, "<espeak>")


def run(quick: bool) -> None:
    print(f"CPU: {cpu_model()} ({os.cpu_count()} logical cores), Python {platform.python_version()}")
    en = load_phoneme_set("en")
    sentences = ENGLISH[:2] if quick else ENGLISH
    rows: dict[str, list] = {k: [] for k in ("ps_align", "dtw_align", "ps_rec", "recognise", "fallback")}
    rtf: dict[str, list] = {k: [] for k in rows}
    for text in sentences:
        for voice, rate in EN_VOICES:
            sp = espeak.synthesize(text, voice=voice, rate=rate)
            a = to_audio(sp)
            truth = sp.timings
            for key, method in (("ps_align", "pocketsphinx"), ("dtw_align", "espeak")):
                r = audio_timings(a, transcript=text, lang="en", method=method)
                if r.method == method:
                    rows[key].append(boundary_errors(r.timings, truth, en)["errors"])
                rtf[key].append(r.seconds / a.duration)
            t0 = time.perf_counter()
            ps = pocketsphinx_phones(a)
            rtf["ps_rec"].append((time.perf_counter() - t0) / a.duration)
            rows["ps_rec"].append(closure_recall(lipsync(ps, lang=en), truth, en))
            for key, method in (("recognise", "recognise"), ("fallback", "fallback")):
                r = audio_timings(a, lang="en", method=method)
                rows[key].append(closure_recall(lipsync(r.timings, lang=r.pset), truth, en))
                rtf[key].append(r.seconds / a.duration)
    n = len(sentences) * len(EN_VOICES)
    print(f"English: {len(sentences)} sentences × {len(EN_VOICES)} voices ({', '.join(v for v, _ in EN_VOICES)}) = {n} utterances")
    for key, label in (("ps_align", "pocketsphinx forced alignment"), ("dtw_align", "espeak-ng DTW alignment")):
        e = np.concatenate(rows[key]) * 1000 if rows[key] else np.array([np.nan])
        med = float(np.median(e))
        print(f"  with transcript, {label:30s}: median boundary error {med:5.1f} ms (p90 {np.percentile(e, 90):5.1f} ms, "
              f"{e.size} boundaries, {len(rows[key])}/{n} aligned), goal ≤ 30 ms: {'met' if med <= 30 else 'NOT met'}; "
              f"RTF {np.mean(rtf[key]):.3f}")
        record("speech_audio", f"English, with transcript, {label}: median boundary error", med, "ms", goal="<= 30",
               detail=f"p90 {np.percentile(e, 90):.1f} ms; {e.size} boundaries, {len(rows[key])}/{n} utterances "
               f"aligned; RTF {np.mean(rtf[key]):.3f}", group="english", summary=key == "dtw_align")
    for key, label in (("ps_rec", "pocketsphinx phone recognition"), ("recognise", "recognition + acoustic closures"),
                       ("fallback", "acoustic fallback")):
        ok = sum(r["ok"] for r in rows[key])
        cnt = sum(r["count"] for r in rows[key])
        closed = np.mean([r["closed_share"] for r in rows[key]])
        goal = f", goal ≥ 90 %: {'met' if ok / cnt >= 0.9 else 'NOT met'}" if key != "ps_rec" else ""
        print(f"  no transcript, {label:32s}: bilabial closure recall {ok}/{cnt} = {100 * ok / cnt:5.1f} %{goal} "
              f"(lips closed {100 * closed:.0f} % of frames, pauses included); RTF {np.mean(rtf[key]):.3f}")
        record("speech_audio", f"English, no transcript, {label}: bilabial closure recall", 100 * ok / cnt, "%",
               goal=">= 90" if key != "ps_rec" else None, detail=f"{ok}/{cnt}; lips closed {100 * closed:.0f} % of "
               f"frames, pauses included; RTF {np.mean(rtf[key]):.3f}", group="english", fmt=".1f")
    print("Other languages (voice variant +f2 at rate 150 as the audio; alignment renders the default voice at a matched rate):")
    langs = list(OTHER)[:3] if quick else list(OTHER)
    for lang in langs:
        pset = load_phoneme_set(lang)
        try:
            sp = espeak.synthesize(OTHER[lang], voice=f"{pset.espeak_voice}+f2", rate=150, ipa=True)
        except Exception:     # a voice without variants: the plain voice at another rate
            sp = espeak.synthesize(OTHER[lang], voice=pset.espeak_voice, rate=150, ipa=True)
        a = to_audio(sp)
        r = audio_timings(a, transcript=OTHER[lang], lang=lang, method="espeak")
        be = boundary_errors(r.timings, sp.timings, pset)
        rf = audio_timings(a, lang=lang, method="fallback")
        cr = closure_recall(lipsync(rf.timings, lang=pset), sp.timings, pset)
        print(f"  {lang}: DTW alignment median boundary error {be['median_ms']:5.1f} ms ({be['matched']} boundaries, "
              f"confidence {r.confidence:.2f}, RTF {r.seconds / a.duration:.3f}); fallback closure recall "
              f"{cr['ok']}/{cr['count']} (RTF {rf.seconds / a.duration:.3f})")
        record("speech_audio", f"{lang}: DTW alignment, median boundary error", be["median_ms"], "ms",
               detail=f"{be['matched']} boundaries, confidence {r.confidence:.2f}, RTF {r.seconds / a.duration:.3f}; "
               f"fallback closure recall {cr['ok']}/{cr['count']}", group="languages")


def matrix() -> None:
    """The language matrix (facedefs/languages.toml [sample]) on the default model's decoded mesh."""
    import tomllib

    from mpeg4fa._data import data_dir
    from mpeg4fa.model import load_model
    from mpeg4fa.quality import closure_calibration
    from mpeg4fa.quality.articulation import articulation_summary, mesh_articulation
    from mpeg4fa.speech.say import say

    samples = tomllib.loads((data_dir("facedefs") / "languages.toml").read_text(encoding="utf-8"))["sample"]
    model = load_model(None)
    cal = closure_calibration(model)
    print("Language matrix on the default model (MNS counts; closed ≤ 20, protruded ≥ 60, tucked ≥ 40):")
    print("| language | voice | phonemes | bilabial closed | rounded protrude | labiodental tuck | jaw open / close vowels | say RTF |")
    print("|---|---|---|---|---|---|---|---|")
    for lang, text in samples.items():
        t0 = time.perf_counter()
        u = say(text, lang=lang, calibration=cal)
        dt = time.perf_counter() - t0
        s = articulation_summary(mesh_articulation(model, u.stream, u.speech.timings, u.phoneme_set))

        def f(d):
            return f"{d['ok']}/{d['count']}" if d["count"] else "–"

        print(f"| {lang} | {u.phoneme_set.espeak_voice} | {len(u.speech.timings)} | {f(s['bilabial'])} | "
              f"{f(s['rounded'])} | {f(s['labiodental'])} | {s['jaw_open']:.0f} / {s['jaw_close']:.0f} | "
              f"{dt / u.speech.duration:.3f} |")
        shares = [s[k]["ok"] / s[k]["count"] for k in ("bilabial", "rounded", "labiodental") if s[k]["count"]]
        record("speech_audio", f"{lang} ({u.phoneme_set.espeak_voice}): bilabials closed, rounded vowels "
               f"protruded, labiodentals tucked", 100 * min(shares), "% (the lowest of the three)", goal="== 100",
               detail=f"{f(s['bilabial'])}, {f(s['rounded'])}, {f(s['labiodental'])}; chin drop open / close vowels "
                      f"{s['jaw_open']:.0f} / {s['jaw_close']:.0f} MNS; {len(u.speech.timings)} phonemes; "
                      f"say {dt / u.speech.duration:.3f} s per s of speech", group="matrix", fmt=".0f")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sentences and languages")
    ap.add_argument("--matrix", action="store_true", help="also print the language matrix (mesh measures)")
    args = ap.parse_args()
    run(args.quick)
    if args.matrix:
        matrix()
