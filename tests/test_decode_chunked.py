"""Issue 20: decoding to an .npz file in chunks overlaps writing with decoding (the next chunk is decoded in a
thread while the current one is written) and keeps memory bounded; the file is the same as one written from
the whole animation, and a failing producer's own error reaches the caller."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from mpeg4fa.animate import decode, decode_iter
from mpeg4fa.errors import ExportError, ValidationError
from mpeg4fa.export import write
from mpeg4fa.export.npz import read
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import synthetic_face


def _setup(t=70):
    model = FaceModel.from_scene(synthetic_face(120, faps=(3, 4), region=0.5))
    st = FapStream.empty(t, 25.0)
    rng = np.random.default_rng(1)
    for f in (3, 4):
        st.set_fap(f, rng.integers(-300, 300, t).astype(float))
    return model, st


def test_chunked_file_equals_the_whole_animation_and_chunks_come_from_another_thread(tmp_path):
    model, st = _setup()
    producers = set()

    def chunks():
        for c in decode_iter(model, st, chunk=16, exact=False, range_check="lenient"):
            producers.add(threading.current_thread().name)
            yield c

    write(chunks(), tmp_path / "c.npz")
    write(decode(model, st, exact=False, range_check="lenient"), tmp_path / "w.npz")
    a, b = read(tmp_path / "c.npz"), read(tmp_path / "w.npz")
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert producers == {"mpeg4fa-npz-ahead"}            # decoded ahead, off the writing thread


def test_a_failing_producer_raises_its_own_error_and_leaves_no_file(tmp_path):
    model, st = _setup()

    def chunks():
        for i, c in enumerate(decode_iter(model, st, chunk=16, exact=False, range_check="lenient")):
            if i == 2:
                raise ValidationError("boom in chunk 2")
            yield c

    with pytest.raises(ValidationError, match="boom in chunk 2"):
        write(chunks(), tmp_path / "x.npz")
    assert not (tmp_path / "x.npz").exists()


def test_a_wrong_frame_count_is_the_export_error_not_a_zipfile_one(tmp_path):
    model, st = _setup(40)
    one = next(decode_iter(model, st, chunk=16, exact=False, range_check="lenient"))   # says 40 frames in all

    def same():
        for _ in range(4):
            yield one

    with pytest.raises(ExportError, match="expected 40 frames, got 64"):
        write(same(), tmp_path / "y.npz")
    assert not (tmp_path / "y.npz").exists()
