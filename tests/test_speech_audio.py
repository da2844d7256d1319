"""Lip sync from audio (issue 23): reading WAV/FLAC/OGG/MP3, bad input, forced alignment (pocketsphinx's
bundled English model; DTW against espeak-ng for every language), phoneme recognition, the acoustic
fallback — measured on espeak-ng speech whose phoneme events are the truth.

Goals from the issue: median boundary error with a transcript ≤ 30 ms; bilabial closure recall without a
transcript ≥ 90 % in English.  The sentences and voices here differ from those the fallback was tuned on.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf
from hypothesis import given, settings
from hypothesis import strategies as st

from _support import optional
from mpeg4fa.errors import MissingDependencyError, Mpeg4faError, ParseError, ValidationError
from mpeg4fa.quality.alignment import boundary_errors, closure_recall
from mpeg4fa.speech import espeak, lipsync, load_phoneme_set
from mpeg4fa.speech.audio import Audio, read_audio, resample
from mpeg4fa.speech.recognize import audio_timings

CLI = str(Path(sys.executable).with_name("mpeg4fa"))


def _espeak():
    try:
        espeak.load_library()
    except MissingDependencyError:
        optional("espeak", "libespeak-ng is not installed (apt-get install espeak-ng)")


def _speech(text, voice="en-us", rate=175, ipa=False):
    _espeak()
    sp = espeak.synthesize(text, voice=voice, rate=rate, ipa=ipa)
    return sp, Audio(resample(sp.samples.astype(np.float32) / 32768, sp.sample_rate, 16000), 16000, "<espeak>")


def tone(sr=22050, seconds=0.5, f=440.0, amp=0.5):
    t = np.arange(int(sr * seconds)) / sr
    return (amp * np.sin(2 * np.pi * f * t)).astype(np.float32)


# -- reading -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt, subtype, suffix", [("WAV", "PCM_16", ".wav"), ("WAV", "FLOAT", ".wav"),
                                                  ("FLAC", "PCM_24", ".flac"), ("OGG", "VORBIS", ".ogg"),
                                                  ("MP3", "MPEG_LAYER_III", ".mp3")])
def test_formats_read_and_resample(tmp_path, fmt, subtype, suffix):
    p = tmp_path / f"a{suffix}"
    sf.write(p, np.c_[tone(), tone()], 22050, format=fmt, subtype=subtype)     # stereo: mixed down
    a = read_audio(p, 16000)
    assert a.sample_rate == 16000 and abs(a.duration - 0.5) < 0.06
    spec = np.abs(np.fft.rfft(a.samples[1000:7000]))
    assert abs(np.fft.rfftfreq(6000, 1 / 16000)[np.argmax(spec)] - 440) < 6       # the tone survives
    assert any(d.code == "audio-mono" for d in a.diagnostics)


def test_ffmpeg_decodes_what_libsndfile_refuses(tmp_path):
    from mpeg4fa.speech.audio import _ffmpeg_decode

    p = tmp_path / "a.mp3"
    sf.write(p, tone(), 22050, format="MP3", subtype="MPEG_LAYER_III")
    x = _ffmpeg_decode(str(p), 16000)
    assert abs(x.size / 16000 - 0.5) < 0.08 and np.abs(x).max() > 0.3


def test_bad_audio(tmp_path):
    empty = tmp_path / "empty.wav"
    empty.write_bytes(b"")
    with pytest.raises(ValidationError, match="empty"):
        read_audio(empty)
    silent = tmp_path / "silent.wav"
    sf.write(silent, np.zeros(8000, np.float32), 16000)
    with pytest.raises(ValidationError, match="silent"):
        read_audio(silent)
    broken = tmp_path / "broken.wav"
    broken.write_bytes(b"RIFF\x24\x00\x00\x00WAVEfmt \x10\x00\x00\x00\x07\x00" + b"\x00" * 40)
    with pytest.raises(ParseError, match="sample format"):
        read_audio(broken)
    notaudio = tmp_path / "notes.mp3"
    notaudio.write_text("this is not audio at all\n")
    with pytest.raises(ValidationError):
        read_audio(notaudio)
    nan = tmp_path / "nan.wav"
    x = tone(16000)
    x[100] = np.nan
    sf.write(nan, x, 16000, subtype="FLOAT")
    with pytest.raises(ValidationError, match="non-finite"):
        read_audio(nan)
    clipped = tmp_path / "clipped.wav"
    sf.write(clipped, np.clip(tone(16000, amp=3.0), -1, 1), 16000)
    a = read_audio(clipped)
    assert [d.code for d in a.diagnostics] == ["audio-clipped"]


@settings(max_examples=40, deadline=None)
@given(st.binary(max_size=300), st.sampled_from([b"RIFF", b"fLaC", b"OggS", b"ID3", b""]))
def test_fuzz_garbage_audio_is_an_error_not_a_crash(tmp_path_factory, data, magic):
    p = tmp_path_factory.mktemp("fz") / "x.wav"
    p.write_bytes(magic + data)
    try:
        read_audio(p)
    except Mpeg4faError:
        pass


# -- measured on espeak-ng speech --------------------------------------------------------------------------
EN = "Bob bought a big map of Memphis before the baby woke up."


@pytest.mark.parametrize("voice, rate", [("en-gb-x-rp", 160), ("en-us-nyc", 190)])
def test_english_with_and_without_transcript(voice, rate):
    sp, a = _speech(EN, voice, rate)
    en = load_phoneme_set("en")
    r = audio_timings(a, transcript=EN, lang="en")
    assert r.method == "pocketsphinx" and r.confidence >= 0.2
    be = boundary_errors(r.timings, sp.timings, en)
    assert be["matched"] >= 0.7 * be["truth_phonemes"] and be["median_ms"] <= 30, be
    d = audio_timings(a, transcript=EN, lang="en", method="espeak")
    assert boundary_errors(d.timings, sp.timings, en)["median_ms"] <= 30
    rec = audio_timings(a, lang="en")
    assert rec.method == "recognise" and rec.confidence is None
    cr = closure_recall(lipsync(rec.timings, lang=rec.pset), sp.timings, en)
    assert cr["count"] >= 8 and cr["recall"] >= 0.9, cr
    fb = audio_timings(a, lang="en", method="fallback")
    assert closure_recall(lipsync(fb.timings, lang=fb.pset), sp.timings, en)["recall"] >= 0.8


@pytest.mark.parametrize("lang, text", [("fr", "Mon père a mis une belle pomme bleue dans le panier."),
                                        ("de", "Mein Bruder baut im Sommer ein Boot am blauen Meer.")])
def test_other_languages_align_by_dtw_against_espeak(lang, text):
    pset = load_phoneme_set(lang)
    sp, a = _speech(text, f"{pset.espeak_voice}+m3", 150, ipa=True)     # another voice variant, slower
    r = audio_timings(a, transcript=text, lang=lang)
    assert r.method == "espeak" and r.confidence >= 0.2
    assert boundary_errors(r.timings, sp.timings, pset)["median_ms"] <= 30
    fb = audio_timings(a, lang=lang)
    assert fb.method == "fallback"
    assert closure_recall(lipsync(fb.timings, lang=pset), sp.timings, pset)["recall"] >= 0.6


def test_a_transcript_of_other_words_is_refused():
    _, a = _speech(EN)
    with pytest.raises(ValidationError, match="does not match"):
        audio_timings(a, transcript="The weather is nice today in this little town.", lang="en",
                      method="espeak")


# -- the command -------------------------------------------------------------------------------------------
def test_cli_audio_in(tmp_path):
    sp, _ = _speech(EN, "en-gb-x-rp", 160)
    wav = tmp_path / "speech.wav"
    espeak.write_wav(wav, sp.samples, sp.sample_rate)
    tr = tmp_path / "words.txt"
    tr.write_text(EN + "\n", encoding="utf-8")
    out = tmp_path / "o.fap"
    r = subprocess.run([CLI, "lipsync", str(wav), "--transcript", str(tr), "-o", str(out), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["method"] == "pocketsphinx" and info["confidence"] >= 0.2 and out.exists()
    assert abs(info["duration_s"] - sp.duration) < 0.05
    # wrong words: one line, exit 2, no output
    out2 = tmp_path / "o2.fap"
    r = subprocess.run([CLI, "lipsync", str(wav), "--transcript", "the weather is nice in this little town",
                        "--method", "espeak", "-o", str(out2)], capture_output=True, text=True)
    assert r.returncode == 2 and not out2.exists()
    assert r.stderr.count("\n") == 1 and "does not match the audio" in r.stderr
    # silent audio
    silent = tmp_path / "silent.wav"
    sf.write(silent, np.zeros(16000, np.float32), 16000)
    r = subprocess.run([CLI, "lipsync", str(silent), "-o", str(out2)], capture_output=True, text=True)
    assert r.returncode == 2 and f"{silent}: error: the audio is silent" in r.stderr and not out2.exists()
    # clipped audio: a warning, and the stream is still written
    clip = tmp_path / "clip.wav"
    x = sp.samples.astype(np.float32) / 32768 * 8
    sf.write(clip, np.clip(x, -1, 1), sp.sample_rate)
    r = subprocess.run([CLI, "lipsync", str(clip), "--method", "fallback", "-o", str(out2)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "warning: the audio is clipped" in r.stderr and out2.exists()


def test_audio_is_told_from_timings_by_suffix_or_magic(tmp_path):
    from mpeg4fa.speech.audio import is_audio_path

    wav = tmp_path / "speech.bin"
    sf.write(wav, tone(16000), 16000, format="WAV")
    tg = tmp_path / "t.TextGrid"
    tg.write_bytes("File type = \"ooTextFile\"\n".encode("utf-16"))       # starts with the BOM FF FE
    assert is_audio_path(wav) and is_audio_path(tmp_path / "x.MP3") and not is_audio_path(tg)


def test_noise_and_unknown_words_do_not_break_the_paths():
    rng = np.random.default_rng(3)
    noise = Audio((0.2 * rng.standard_normal(16000)).astype(np.float32), 16000, "<noise>")
    for method in ("fallback", "recognise"):
        r = audio_timings(noise, lang="en", method=method)
        assert len(r.timings) >= 1 and r.timings.duration == pytest.approx(1.0, abs=0.02)
    sp, a = _speech("Bob met Zorblax by the pub.", "en-us", 170)
    r = audio_timings(a, transcript="Bob met Zorblax by the pub.", lang="en")
    assert r.method == "espeak" and any("zorblax" in d.message for d in r.diagnostics)
    assert boundary_errors(r.timings, sp.timings, load_phoneme_set("en"))["median_ms"] <= 30
