"""Rendering (issue 7): camera framing, normals, pixel-level checks on a synthetic head, MP4 + audio, the
OpenGL check.  Expected directions come from the spec: FAP 49 positive turns the head to the face's left
(+x, DECISIONS D4 worked example 1), and a front camera looking along −z shows +x on the image's right."""

from __future__ import annotations

import subprocess
import sys
import wave
from pathlib import Path

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.errors import ExportError, MissingDependencyError
from mpeg4fa.render import camera as C
from mpeg4fa.render import gl
from mpeg4fa.testing.heads import synthetic_head, uv_sphere

SIZE = 160


def luma(img: np.ndarray) -> np.ndarray:
    """(H, W) Rec. 601 luma of an (H, W, 3) uint8 image."""
    return img[..., :3].astype(np.float64) @ [0.299, 0.587, 0.114]


def dark_pixels(img: np.ndarray) -> int:
    """Pixels darker than lit skin, lips or the background: the mouth interior (luma < 60)."""
    return int((luma(img) < 60).sum())


# ---------------------------------------------------------------- pure numpy: camera and normals

def test_front_camera_shows_face_left_on_image_right():
    fp = synthetic_head().feature_points
    cam = C.frame_camera(fp, fp, "front")
    np.testing.assert_allclose(cam.direction, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(cam.right, [1, 0, 0], atol=1e-12)
    left_eye, right_eye = fp[spec.fdp_index("3.5")], fp[spec.fdp_index("3.6")]
    (c_left, _), (c_right, _) = C.project(np.array([left_eye, right_eye]), cam, 200, 200)
    assert c_left > 100 > c_right


def test_framing_fills_the_frame_and_keeps_eyes_level_on_a_rolled_model():
    fp = synthetic_head().feature_points
    a = 0.3  # roll the whole model about z
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    rolled = fp @ rot.T
    cam = C.frame_camera(rolled, rolled, "front")
    px = C.project(rolled[np.isfinite(rolled).all(1)], cam, 300, 300)
    eyes = C.project(rolled[[spec.fdp_index("3.5"), spec.fdp_index("3.6")]], cam, 300, 300)
    assert abs(eyes[0, 1] - eyes[1, 1]) < 1e-6          # eyes level
    assert px.min() >= 0 and px.max() <= 300            # all feature points in view
    extent = max(np.ptp(px[:, 0]), np.ptp(px[:, 1]))
    assert extent > 0.7 * 300                           # the face fills the frame


@pytest.mark.parametrize("view,expect", [("three-quarter", 35.0), ("profile", 90.0)])
def test_view_azimuth(view, expect):
    fp = synthetic_head().feature_points
    cam = C.frame_camera(fp, fp, view)
    to_cam = -cam.direction
    assert np.degrees(np.arctan2(to_cam[0], to_cam[2])) == pytest.approx(expect, abs=1e-9)


def test_vertex_normals_of_a_sphere_are_radial():
    p, f = uv_sphere(24, 48)
    n = C.vertex_normals(p, f)
    radial = p / np.linalg.norm(p, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", n, radial).min() > 0.995


def test_unknown_view_is_refused():
    with pytest.raises(ValueError, match="unknown view"):
        C.frame_camera(np.zeros((3, 3)) + np.eye(3), None, "top")


# ---------------------------------------------------------------- pixels

@pytest.fixture(scope="module")
def jaw_yaw_images():
    from mpeg4fa.render import Renderer

    anim = synthetic_head(jaw=[0, 1, 0, 0], yaw=[0, 0, 0.4, -0.4])
    with Renderer(anim, size=SIZE) as r:
        imgs = [r.frame_index(i) for i in range(4)]
    return anim, imgs


def test_open_jaw_shows_more_dark_mouth_interior(jaw_yaw_images):
    _, (neutral, jaw_open, _, _) = jaw_yaw_images
    assert neutral.shape == (SIZE, SIZE, 3) and neutral.dtype == np.uint8
    assert dark_pixels(jaw_open) > 1.5 * dark_pixels(neutral) + 20


def _front_colored(anim):
    """Colour the neutral front of the head (z > 6) pure red, the rest blue, for an unlit render."""
    for m in anim.meshes:
        front = m.points[0][:, 2] > 6.0
        vc = np.zeros((m.points.shape[1], 3), np.float32)
        vc[front] = (1, 0, 0)
        vc[~front] = (0, 0, 1)
        m.vertex_colors = vc
    return anim


def _red_centroid_x(img: np.ndarray) -> float:
    red = (img[:, :, 0] > 150) & (img[:, :, 2] < 100)
    assert red.sum() > 50
    return float(np.nonzero(red)[1].mean())


def test_head_yaw_moves_the_face_to_the_image_right():
    from mpeg4fa.render import Renderer

    anim = _front_colored(synthetic_head(yaw=[0.0, 0.4, -0.4]))
    with Renderer(anim, size=SIZE, lighting=False) as r:
        x0, xp, xn = (_red_centroid_x(r.frame_index(i)) for i in range(3))
    assert xp > x0 + 5          # FAP 49 > 0: face's left (+x) = image right
    assert xn < x0 - 5


def test_normals_are_recomputed_per_frame():
    """Frame 1 rendered after frame 0 must equal frame 1 rendered first (stale normals would differ)."""
    from mpeg4fa.animate.animation import Animation
    from mpeg4fa.render import Renderer

    anim = synthetic_head(jaw=[0, 1], yaw=[0, 0.5])
    with Renderer(anim, size=SIZE) as r:
        r.frame_index(0)
        later = r.frame_index(1).astype(int)
    only = Animation(anim.frame_numbers[:1], anim.times[:1], anim.fps,
                     [type(m)(m.name, m.faces, m.points[1:2], color=m.color) for m in anim.meshes],
                     feature_points=anim.feature_points)
    with Renderer(only, size=SIZE) as r:
        fresh = r.frame_index(0).astype(int)
    assert np.abs(later - fresh).max() <= 2


def test_overlay_draws_feature_points_and_fap_values():
    from mpeg4fa.fap.stream import FapStream
    from mpeg4fa.render import Renderer

    anim = synthetic_head(n_frames=2)
    st = FapStream.empty(2)
    st.set_fap(3, 512.0, frames=slice(1, 2))
    with Renderer(anim, size=SIZE) as r:
        plain = r.frame_index(1)
    with Renderer(anim, size=SIZE, overlay=True, stream=st) as r:
        over0, over1 = r.frame_index(0), r.frame_index(1)
    red = lambda im: int(((im[:, :, 0] > 180) & (im[:, :, 1] < 60) & (im[:, :, 2] < 60)).sum())  # noqa: E731
    assert red(plain) == 0 and red(over1) > 20
    plain = plain.astype(int)
    # frame 1 lists FAP 3, frame 0 lists none (same geometry): frame 1's text box covers more pixels
    is_red = lambda im: (im[:, :, 0] > 180) & (im[:, :, 1] < 60) & (im[:, :, 2] < 60)  # noqa: E731
    box = lambda im: int(((np.abs(im.astype(int) - plain).max(axis=2) > 15) & ~is_red(im)).sum())  # noqa: E731
    assert box(over1) > box(over0) > 0


# ---------------------------------------------------------------- video

def _wav(path: Path, seconds: float, rate: int = 16000) -> Path:
    t = np.arange(int(seconds * rate)) / rate
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes((np.sin(2 * np.pi * 440 * t) * 8000).astype(np.int16).tobytes())
    return path


@pytest.mark.parametrize("audio_s", [0.5, 1.3])
def test_mp4_has_frame_count_size_and_audio_of_stream_duration(tmp_path, audio_s):
    from mpeg4fa.render import probe_media, render_video

    anim = synthetic_head(jaw=np.linspace(0, 1, 20))  # 20 frames at 25 fps = 0.8 s
    out = tmp_path / "a.mp4"
    n = render_video(anim, out, audio=_wav(tmp_path / "s.wav", audio_s), size=128)
    assert n == 20
    info = probe_media(out)
    assert (info["video_codec"], info["width"], info["height"], info["n_frames"]) == ("h264", 128, 128, 20)
    assert info["fps"] == 25.0
    assert info["audio_codec"] == "aac"
    assert info["audio_duration"] == pytest.approx(0.8, abs=0.07)
    assert list(tmp_path.glob(".*")) == []  # no temporary left


def test_mp4_first_and_last_frames_match_the_animation(tmp_path):
    import imageio_ffmpeg

    from mpeg4fa.render import Renderer, render_video

    anim = synthetic_head(jaw=[0.0] * 5 + [1.0] * 5)
    out = tmp_path / "b.mp4"
    render_video(anim, out, size=128, fps=50)  # 0.4 s at 50 fps = 20 frames
    gen = imageio_ffmpeg.read_frames(str(out))
    meta = next(gen)
    frames = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in gen]
    assert len(frames) == 20
    with Renderer(anim, size=128) as r:
        first, last = r.frame_index(0).astype(int), r.frame_index(9).astype(int)
    assert np.abs(frames[0] - first).mean() < 3 < np.abs(frames[0] - last).mean()
    assert np.abs(frames[-1] - last).mean() < 3


def test_failed_encode_leaves_no_file(tmp_path):
    from mpeg4fa.render import render_video

    bad = tmp_path / "noise.wav"
    bad.write_bytes(b"not a sound file at all" * 10)
    out = tmp_path / "c.mp4"
    with pytest.raises(ExportError, match="ffmpeg"):
        render_video(synthetic_head(n_frames=3), out, audio=bad, size=64)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["noise.wav"]


def test_compare_png_is_two_labelled_panels(tmp_path):
    import imageio.v3 as iio

    from mpeg4fa.render import render_compare

    a, b = synthetic_head(jaw=[0.0]), synthetic_head(jaw=[1.0])
    n = render_compare([a, b], ["neutral", "open"], tmp_path / "c.png", size=128)
    img = iio.imread(tmp_path / "c.png")
    assert n == 1 and img.shape == (128, 256, 3)
    assert dark_pixels(img[:, 128:]) > dark_pixels(img[:, :128])
    text = lambda im: int((im[:20].max(axis=2) < 60).sum())  # dark label text at the top  # noqa: E731
    assert text(img[:, :128]) > 5 and text(img[:, 128:]) > 5


def test_png_path_must_end_in_png(tmp_path):
    from mpeg4fa.render import render_png

    with pytest.raises(ExportError, match=".png"):
        render_png(synthetic_head(), tmp_path / "x.jpg")


# ---------------------------------------------------------------- OpenGL check and lazy imports

def test_check_gl_passes_here():
    gl.check_gl(force=True)


@pytest.mark.parametrize("snippet", ["import os; os.abort()", "print('MPEG4FA_GL 0 vtkEGLRenderWindow')",
                                     "raise SystemExit(3)"])
def test_check_gl_failure_names_the_packages(monkeypatch, snippet):
    monkeypatch.setattr(gl, "_PROBE_SNIPPET", snippet)
    with pytest.raises(MissingDependencyError) as exc:
        gl.check_gl(force=True)
    msg = str(exc.value)
    assert "no OpenGL context" in msg
    for pkg in ("libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libosmesa6"):
        assert pkg in msg


def test_cli_exits_2_without_opengl(monkeypatch, tmp_path, capsys):
    from mpeg4fa.cli import main

    monkeypatch.setattr(gl, "_checked", False)
    monkeypatch.setattr(gl, "_probe_context", lambda: "EGL: eglInitialize failed")
    stream = tmp_path / "s.fap"
    stream.write_text("2.1 x 25 1\n")
    rc = main(["render", str(stream), "-o", str(tmp_path / "o.png")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "eglInitialize failed" in err and "libosmesa6" in err
    assert not (tmp_path / "o.png").exists()


def test_imports_are_lazy():
    code = ("import sys, mpeg4fa.render, mpeg4fa.cli.render_cmd, mpeg4fa.render.sheet; "
            "bad = [m for m in ('pyvista', 'vtk', 'vtkmodules', 'imageio', 'PIL') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=Path(__file__).resolve().parents[1])
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_normals_operator_matches_the_reference_on_a_deformed_mesh():
    p, f = uv_sphere(16, 32)
    rng = np.random.default_rng(1)
    q = p * (1 + 0.2 * rng.random((len(p), 1))).astype(np.float32)
    # independent reference: per-triangle np.cross accumulated with np.add.at
    tri = q[f].astype(np.float64)
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ref = np.zeros((len(q), 3))
    for k in range(3):
        np.add.at(ref, f[:, k], fn)
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    np.testing.assert_allclose(C.NormalsOperator(f, len(q))(q), ref, atol=1e-5)
    np.testing.assert_allclose(C.vertex_normals(q, f), ref, atol=1e-5)


def test_auto_culling_only_when_it_changes_no_pixel():
    from mpeg4fa.animate.animation import AnimatedMesh
    from mpeg4fa.render import Renderer

    p, f = uv_sphere(16, 32)
    closed = AnimatedMesh("ball", f, p[None].copy())
    inverted = AnimatedMesh("ball", f[:, ::-1].copy(), p[None].copy())   # inward-facing triangles
    with Renderer([closed], size=64) as r:
        assert r.culling is True
    with Renderer([inverted], size=64) as r:
        assert r.culling is False
        assert (r.frame_index(0).astype(int).sum(axis=2) < 600).sum() > 500   # the ball is still drawn
    with Renderer(synthetic_head(jaw=[0, 1]), size=64) as r:   # the open slit shows the sphere's inside
        assert r.culling is False


# ---------------------------------------------------------------- what VTK draws (batched actors)

def _reference_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Independent smooth normals: per-triangle np.cross (float64) accumulated with np.add.at, normalised."""
    tri = np.asarray(points, np.float64)[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ref = np.zeros((len(points), 3))
    for k in range(3):
        np.add.at(ref, faces[:, k], fn)
    length = np.linalg.norm(ref, axis=1, keepdims=True)
    return np.divide(ref, length, out=np.zeros_like(ref), where=length > 0)  # unused vertices: zero


def test_drawn_normals_are_recomputed_per_frame_for_each_mesh():
    """The normals VTK draws are those of the frame's deformed points, per mesh (head and nose share an actor
    but no normals), after rendering other frames before; never the neutral or a previous frame's."""
    from mpeg4fa.render import Renderer

    anim = synthetic_head(jaw=[0, 1, 0.3], yaw=[0, 0.5, -0.3])
    with Renderer(anim, size=64) as r:
        assert len(r._batches) < len(r.meshes)          # same-coloured head and nose drawn as one actor
        for i in (0, 2, 1):
            r.frame_index(i)
            drawn = r.drawn_geometry()
            for m, (pts, nrm) in zip(r.meshes, drawn):
                np.testing.assert_array_equal(pts, m.points[i])
                used = np.unique(m.faces)
                np.testing.assert_allclose(nrm[used], _reference_normals(m.points[i], m.faces)[used], atol=1e-5)
        # frame 1 turns the head: its normals differ from frame 0's, so a stale array would fail above
        head = anim.meshes[0]
        used = np.unique(head.faces)
        turned = _reference_normals(head.points[1], head.faces) - _reference_normals(head.points[0], head.faces)
        assert np.abs(turned[used]).max() > 0.1


def test_interpolated_frame_draws_blended_points_and_their_normals():
    from mpeg4fa.render import Renderer

    anim = synthetic_head(jaw=[0, 1], yaw=[0, 0.4])
    with Renderer(anim, size=64, interpolate=True) as r:
        r.frame(0.5 / anim.fps)                          # halfway between frames 0 and 1
        for m, (pts, nrm) in zip(r.meshes, r.drawn_geometry()):
            mid = 0.5 * m.points[0] + 0.5 * m.points[1]
            np.testing.assert_allclose(pts, mid, atol=1e-5)
            used = np.unique(m.faces)
            np.testing.assert_allclose(nrm[used], _reference_normals(mid, m.faces)[used], atol=1e-5)


def test_still_meshes_share_an_actor_that_is_never_modified():
    """A mesh that never moves goes into its own batch, which VTK never sees modified (no re-upload); the
    moving batch's points change every frame."""
    from mpeg4fa.animate.animation import AnimatedMesh
    from mpeg4fa.render import Renderer

    p, f = uv_sphere(8, 16)
    still = AnimatedMesh("still", f, np.repeat(p[None], 3, axis=0), color=np.array([0.2, 0.4, 0.8]))
    moving = p[None] + np.array([[[0, 0, 0]], [[3, 0, 0]], [[0, 3, 0]]], np.float32) + 25.0
    moves = AnimatedMesh("moves", f, moving.astype(np.float32), color=np.array([0.2, 0.4, 0.8]))
    with Renderer([still, moves], size=64) as r:
        assert len(r._batches) == 2
        b_still = next(b for b in r._batches if b.members == [0])
        b_moves = next(b for b in r._batches if b.members == [1])
        r.frame_index(0)
        t_still, t_moves = b_still.poly.GetPoints().GetMTime(), b_moves.poly.GetPoints().GetMTime()
        for i in (1, 2):
            r.frame_index(i)
            assert b_still.poly.GetPoints().GetMTime() == t_still
            assert b_moves.poly.GetPoints().GetMTime() > t_moves
            t_moves = b_moves.poly.GetPoints().GetMTime()
            np.testing.assert_array_equal(r.drawn_geometry()[1][0], moving[i])


def test_batched_meshes_keep_their_colours():
    """Vertex-coloured meshes of one batch keep their own colours (unlit: the image shows them exactly)."""
    from mpeg4fa.animate.animation import AnimatedMesh
    from mpeg4fa.render import Renderer

    p, f = uv_sphere(12, 24, radius=4.0)
    left = AnimatedMesh("left", f, (p - [5, 0, 0])[None].astype(np.float32),
                        vertex_colors=np.tile(np.float32([1, 0, 0]), (len(p), 1)))
    right = AnimatedMesh("right", f, (p + [5, 0, 0])[None].astype(np.float32),
                         vertex_colors=np.tile(np.float32([0, 0, 1]), (len(p), 1)))
    with Renderer([left, right], size=96, lighting=False) as r:
        assert len(r._batches) == 1
        img = r.frame_index(0).astype(int)
    red = (img[..., 0] > 200) & (img[..., 2] < 50)
    blue = (img[..., 2] > 200) & (img[..., 0] < 50)
    cols = np.arange(96)[None, :].repeat(96, 0)
    assert red.sum() > 300 and blue.sum() > 300
    assert cols[red].max() < 48 <= cols[blue].min()        # front camera: -x on the image's left
