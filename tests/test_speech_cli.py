"""``mpeg4fa lipsync``, ``say`` and ``quality`` commands, and espeak-ng synthesis (libespeak-ng via ctypes)."""

from __future__ import annotations

import json
import wave

import pytest

from mpeg4fa.cli import main
from mpeg4fa.errors import MissingDependencyError
from mpeg4fa.fap import read_fap
from mpeg4fa.speech import espeak


def _has_espeak() -> bool:
    try:
        espeak.load_library()
        return True
    except MissingDependencyError:
        return False


@pytest.fixture
def espeak_available() -> None:
    """Skip without libespeak-ng (an optional tool), or fail under MPEG4FA_REQUIRE (CI)."""
    if not _has_espeak():
        from _support import optional

        optional("espeak", "libespeak-ng is not installed (apt-get install espeak-ng; make install does it)")


needs_espeak = pytest.mark.usefixtures("espeak_available")


def test_lipsync_command_writes_a_readable_fap(tmp_path, capsys):
    src = tmp_path / "t.txt"
    src.write_text("_ 0 0.1\nm 0.1 0.2\nA: 0.2 0.5\np 0.5 0.58\n")
    out = tmp_path / "o.fap"
    assert main(["lipsync", str(src), "-o", str(out), "--fps", "50", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    s = read_fap(out)
    assert s.fps == 50 and s.n_frames == info["frames"] == 29     # ceil(0.58 × 50)
    gap = -s.values[:, 3] - s.values[:, 4]       # open_jaw leaves the lips alone (faps.csv)
    assert gap[5:11].max() <= 20 and gap[25:30].max() <= 20      # /m/ 0.10–0.20 s, /p/ 0.50–0.58 s
    assert 3 in info["faps"] and 17 in info["faps"]
    # --visemes adds FAP 1; the file holds exactly the stream the library makes (writer/reader round trip)
    from mpeg4fa.speech import lipsync, read_timings

    assert main(["lipsync", str(src), "-o", str(out), "--fps", "50", "--visemes"]) == 0
    back = read_fap(out)
    assert back.mask[:, 0].all() and back.equals(lipsync(read_timings(src), fps=50, visemes=True).rounded())


def test_lipsync_command_positioned_error(tmp_path, capsys):
    src = tmp_path / "bad.txt"
    src.write_text("p 0 0.1\nb 0.1 zz\n")
    out = tmp_path / "o.fap"
    assert main(["lipsync", str(src), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{src}:2:7: error: expected end time" in err
    assert not out.exists()


def test_quality_command(tmp_path, capsys):
    src = tmp_path / "t.txt"
    src.write_text("b 0 0.1\nu: 0.1 0.3\nf 0.3 0.4\n")
    out = tmp_path / "o.fap"
    assert main(["lipsync", str(src), "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["quality", str(out), "--timings", str(src), "--json", "--strict"]) == 0
    q = json.loads(capsys.readouterr().out)
    assert q["bilabial"]["share"] == 1.0 and q["rounded"]["share"] == 1.0 and q["labiodental"]["share"] == 1.0
    assert q["turning_points"] >= 1 and q["jerk_rms"] > 0
    # an all-zero stream never closes... (neutral lips touch: gap 0 <= bound) but never protrudes
    flat = tmp_path / "flat.fap"
    flat.write_text("2.1 flat 25 10\n" + "".join(f"0 0 1{' 0' * 65}\n{i} 0\n" for i in range(10)))
    assert main(["quality", str(flat), "--timings", str(src), "--strict"]) == 1
    assert "rounded miss: 'u:'" in capsys.readouterr().out


def test_missing_espeak_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(espeak, "_lib", None)
    monkeypatch.setattr(espeak.ctypes.util, "find_library", lambda name: None)

    def no_cdll(name, *a, **k):
        raise OSError(f"{name}: cannot open shared object file")

    monkeypatch.setattr(espeak.ctypes, "CDLL", no_cdll)
    with pytest.raises(MissingDependencyError, match="apt-get install espeak-ng"):
        espeak.synthesize("hello")


@needs_espeak
def test_synthesis_matches_the_recorded_fixture(realdata):
    # same engine, voice and rate as the fixture (README: deterministic for a given espeak-ng version)
    fix = json.loads((realdata / "speech" / "purple_plums.json").read_text())
    sp = espeak.synthesize((realdata / "speech" / "purple_plums.txt").read_text().strip(), voice="en-us")
    want = [e["phoneme"] for e in fix if e["type"] == "phoneme"]
    got = [e["phoneme"] for e in sp.events if e["type"] == "phoneme"]
    assert got == want
    with wave.open(str(realdata / "speech" / "purple_plums.wav")) as w:
        assert sp.sample_rate == w.getframerate()
        # espeak-ng's wave generator keeps state between utterances in one process (its pitch-period phase):
        # the first synthesis of a process matches the recording to the sample, later ones drift by a few
        # pitch periods per second (measured: up to 720 samples over these 2.1 s after other voices ran)
        assert abs(sp.samples.size - w.getnframes()) <= w.getframerate() // 20


@needs_espeak
def test_say_writes_stream_and_audio(tmp_path, capsys):
    out = tmp_path / "hi.fap"
    assert main(["say", "Bob, maybe :-) pop music", "-o", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    s = read_fap(out)
    with wave.open(str(tmp_path / "hi.wav")) as w:
        audio_s = w.getnframes() / w.getframerate()
    assert abs(s.duration - audio_s) <= 1 / 25 + 1e-9 and info["expressions"] == 1
    assert s.mask[:, 1].any() and s.expression[:, 0].max() == 1     # joy bookmark
    gap = -s.values[:, 3] - s.values[:, 4]
    assert gap.max() > 100 and gap.min() <= 20


@needs_espeak
def test_say_spanish_and_wav_output(tmp_path):
    from mpeg4fa.speech.say import say

    u = say("Buenos días, Pablo", voice="es")
    assert u.phoneme_set.language == "es" and u.stream.n_frames > 10
    out = tmp_path / "x.wav"
    assert main(["say", "hola", "--voice", "es", "-o", str(out)]) == 0
    assert out.exists() and (tmp_path / "x.fap").exists()


@needs_espeak
def test_unknown_voice(tmp_path, capsys):
    assert main(["say", "hi", "--voice", "zz-nope", "-o", str(tmp_path / "a.fap")]) == 2
    assert "no voice 'zz-nope'" in capsys.readouterr().err


def test_say_refuses_other_suffixes(tmp_path):
    assert main(["say", "hi", "-o", str(tmp_path / "a.txt")]) == 2


def test_speech_modules_stay_light():
    import subprocess
    import sys

    code = ("import sys, mpeg4fa.cli.speech_cmd, mpeg4fa.speech, mpeg4fa.quality; "
            "print([m for m in ('pyvista', 'vtk', 'pxr', 'trimesh', 'igl', 'scipy', 'pygltflib', 'imageio') "
            "if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    assert out.stdout.strip() == "[]"


@needs_espeak
def test_say_renders_a_talking_face_video(tmp_path, capsys):
    # the whole path of the issue: espeak-ng audio + events -> coarticulation (calibrated on the default
    # model) -> FAP stream -> default face rendered with the audio
    out = tmp_path / "pop.mp4"
    assert main(["say", "Pop :-)", "-o", str(out), "--size", "128", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["outputs"] == [str(out)] and out.stat().st_size > 1000
    assert out.read_bytes()[4:8] == b"ftyp"
