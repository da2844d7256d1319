"""Rendering the default face model (issue 7 checks on the real thing): jaw-open mouth interior, head-yaw
direction, demo frame.  Skipped, with the reason, in a build without the embedded default model."""

from __future__ import annotations

import numpy as np
import pytest

import mpeg4fa
from mpeg4fa import spec
from mpeg4fa.errors import ValidationError

SIZE = 192


def luma(img: np.ndarray) -> np.ndarray:
    """(H, W) Rec. 601 luma of an (H, W, 3) uint8 image."""
    return img[..., :3].astype(np.float64) @ [0.299, 0.587, 0.114]


@pytest.fixture(scope="module")
def model():
    return mpeg4fa.load_model(None)


def _stream(**faps):
    from mpeg4fa.fap.stream import FapStream

    n = max(len(v) for v in faps.values())
    st = FapStream.empty(n)
    for k, v in faps.items():
        st.set_fap(int(k[1:]), np.asarray(v, np.float32))
    return st


def test_open_mouth_shows_dark_mouth_interior(model):
    """A jaw-open frame: open_jaw drops the jaw without moving the lip contour (MPEG4-FBA.md §3, FAP 3), so
    the lower lip follows with the raise_b_* FAPs negative (5, 10, 11 inner; 52, 57, 58 outer), as in the
    Xface streams (anger.fap: FAP 3 = 573 with FAP 5 = −342)."""
    from mpeg4fa.render import Renderer
    from mpeg4fa.render.camera import project

    lower_lip = {f"f{n}": [0, -400] for n in (5, 10, 11, 52, 57, 58)}
    anim = mpeg4fa.decode(model, _stream(f3=[0, 400], **lower_lip), exact=False)
    fp = anim.feature_points
    with Renderer(anim, size=SIZE) as r:
        neutral, jaw = r.frame_index(0), r.frame_index(1)
        # the mouth box: lip corners 8.3/8.4 across, nose base 9.15 to chin 2.1 down
        px = project(fp[[spec.fdp_index(k) for k in ("8.3", "8.4", "9.15", "2.1")]], r.camera, SIZE, SIZE)
    c0, c1 = sorted(px[:2, 0].astype(int))
    r0, r1 = int(px[2, 1]), int(px[3, 1])
    dark = lambda im: int((luma(im[r0:r1, c0:c1]) < 60).sum())  # noqa: E731
    assert dark(jaw) > 2 * dark(neutral) + 30, (dark(neutral), dark(jaw))


def test_head_yaw_turns_the_face_to_the_image_right(model):
    from mpeg4fa.render import Renderer

    anim = mpeg4fa.decode(model, _stream(f49=[0, 30000, -30000]), exact=False)  # ±0.3 rad
    fp = anim.feature_points
    z_eye = fp[spec.fdp_index("3.5"), 2]
    for m in anim.meshes:  # the neutral front of the face red (in front of the eyes' centres), the rest blue
        front = m.points[0][:, 2] > z_eye
        m.vertex_colors = np.where(front[:, None], [1.0, 0, 0], [0, 0, 1.0]).astype(np.float32)
    xs = []
    with Renderer(anim, size=SIZE, lighting=False) as r:
        for i in range(3):
            img = r.frame_index(i)
            red = (img[:, :, 0] > 150) & (img[:, :, 2] < 100)
            xs.append(np.nonzero(red)[1].mean())
    assert xs[1] > xs[0] + 4 and xs[2] < xs[0] - 4, xs


def test_front_view_keeps_eyes_level_and_face_in_frame(model):
    from mpeg4fa.render import Renderer
    from mpeg4fa.render.camera import project

    anim = mpeg4fa.decode(model, _stream(f3=[0]), exact=False)
    with Renderer(anim, size=SIZE) as r:
        img = r.frame_index(0)
        eyes = project(anim.feature_points[[spec.fdp_index("3.5"), spec.fdp_index("3.6")]], r.camera, SIZE, SIZE)
    assert abs(eyes[0, 1] - eyes[1, 1]) < 0.5
    assert eyes[0, 0] > SIZE / 2 > eyes[1, 0]            # left eye (+x) on the image's right
    head = img.astype(int).sum(axis=2) != sum(round(255 * c) for c in (0.80, 0.82, 0.85))
    rows = np.flatnonzero(head.any(axis=1))
    assert rows[-1] - rows[0] > 0.75 * SIZE               # the head fills the frame vertically


def test_demo_frame(model, tmp_path):
    import imageio.v3 as iio

    from mpeg4fa.render import write_demo_frame

    p = write_demo_frame(tmp_path / "img" / "demo_frame.png", model=model, size=256)
    img = iio.imread(p)
    assert img.shape == (256, 256, 3) and img.std() > 10
