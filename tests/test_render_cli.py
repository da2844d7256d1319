"""``mpeg4fa render`` / ``mpeg4fa sheet`` end to end through the real scene parser, .fap reader and decoder,
on a small VRML face written by ``synthetic_head_vrml`` (FAP 3 FaceDefMesh, FAP 49 FaceDefTransform)."""

from __future__ import annotations

import wave

import numpy as np
import pytest

from mpeg4fa.cli import main

SIZE = 128


def luma(img: np.ndarray) -> np.ndarray:
    """(H, W) Rec. 601 luma of an (H, W, 3) uint8 image."""
    return img[..., :3].astype(np.float64) @ [0.299, 0.587, 0.114]


@pytest.fixture(scope="module")
def face(tmp_path_factory):
    from mpeg4fa.fap.stream import FapStream
    from mpeg4fa.fap.writer import write_fap
    from mpeg4fa.testing.heads import synthetic_head_vrml

    d = tmp_path_factory.mktemp("face")
    (d / "face.wrl").write_text(synthetic_head_vrml(resolution=40))
    st = FapStream.empty(3)
    st.set_fap(3, np.array([0, 1024, 0], np.float32))
    st.set_fap(49, np.array([0, 0, 40000], np.float32))  # 0.4 rad (D4: a = P × 1e-5)
    write_fap(st, d / "s.fap")
    with wave.open(str(d / "s.wav"), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(8000)
        w.writeframes(np.zeros(8000, np.int16).tobytes())  # 1 s: cut to the stream's 0.12 s
    return d


def test_render_png_frame(face, capsys):
    out = face / "f.png"
    assert main(["render", str(face / "s.fap"), "--model", str(face / "face.wrl"), "-o", str(out),
                 "--frame", "1", "--size", str(SIZE), "--overlay"]) == 0
    import imageio.v3 as iio

    assert iio.imread(out).shape == (SIZE, SIZE, 3)


def test_render_mp4_with_audio(face, capsys):
    from mpeg4fa.render import probe_media

    out = face / "v.mp4"
    assert main(["render", str(face / "s.fap"), "--model", str(face / "face.wrl"), "-o", str(out),
                 "--audio", str(face / "s.wav"), "--size", str(SIZE), "--no-progress"]) == 0
    info = probe_media(out)
    assert (info["n_frames"], info["width"], info["height"]) == (3, SIZE, SIZE)
    assert info["audio_duration"] == pytest.approx(0.12, abs=0.07)
    assert "3 frames" in capsys.readouterr().out


def test_render_compare_png(face):
    import imageio.v3 as iio

    out = face / "c.png"
    assert main(["render", str(face / "s.fap"), "--model", str(face / "face.wrl"), "-o", str(out),
                 "--compare", str(face / "s.fap"), "--label", "a", "--label", "b", "--size", str(SIZE)]) == 0
    assert iio.imread(out).shape == (SIZE, 2 * SIZE, 3)


@pytest.mark.parametrize("args,needle", [(["-o", "x.gif"], "expected a .mp4 or .png"),
                                         (["-o", "x.png", "--frame", "7"], "outside the stream's frames"),
                                         (["-o", "x.mp4", "--size", "101"], "even size")])
def test_render_usage_errors_exit_2(face, capsys, args, needle):
    args = [a if not a.startswith("x.") else str(face / a) for a in args]
    assert main(["render", str(face / "s.fap"), "--model", str(face / "face.wrl"), *args]) == 2
    assert needle in capsys.readouterr().err
    assert not list(face.glob("x.*"))


def test_decoded_jaw_and_yaw_pixels(face):
    """Through the real decoder: FAP 3 opens the mouth (more dark pixels), FAP 49 > 0 moves the face to the
    image's right (the face's left, +x)."""
    import mpeg4fa
    from mpeg4fa.render import Renderer

    anim = mpeg4fa.decode(mpeg4fa.load_model(face / "face.wrl"), mpeg4fa.read_fap(face / "s.fap"))
    with Renderer(anim, size=SIZE) as r:
        neutral, jaw = r.frame_index(0), r.frame_index(1)
    dark = lambda im: int((luma(im) < 60).sum())  # noqa: E731
    assert dark(jaw) > 1.5 * dark(neutral) + 20
    for m in anim.meshes:  # neutral front of the head red, the rest blue; unlit
        front = m.points[0][:, 2] > 6.0
        m.vertex_colors = np.where(front[:, None], [1.0, 0, 0], [0, 0, 1.0]).astype(np.float32)
    with Renderer(anim, size=SIZE, lighting=False) as r:
        xs = []
        for i in (0, 2):
            img = r.frame_index(i)
            red = (img[:, :, 0] > 150) & (img[:, :, 2] < 100)
            xs.append(np.nonzero(red)[1].mean())
    assert xs[1] > xs[0] + 5


def test_sheet_cli(face, capsys):
    import imageio.v3 as iio

    out = face / "sheet.png"
    assert main(["sheet", str(face / "face.wrl"), "-o", str(out), "--cell", "48", "--fap", "3", "--fap", "49",
                 "--fap", "19", "--columns", "3"]) == 0
    img = iio.imread(out)
    assert img.shape[1] == 3 * 3 * 48
    cap = capsys.readouterr()
    assert "3 entries" in cap.out
    assert "19 close_t_l_eyelid" in cap.err  # the model has no table for FAP 19: reported
