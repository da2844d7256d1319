"""The decoder's output buffer pool (mpeg4fa/animate/buffers.py): recycling, cap, release, views kept alive."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from mpeg4fa import decode
from mpeg4fa.animate import buffers
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import synthetic_face

BIG = (buffers.MIN_BYTES // 12 + 1, 1, 3)          # just above the pooling threshold (float32)


@pytest.fixture(autouse=True)
def _empty_pool(monkeypatch):
    monkeypatch.delenv("MPEG4FA_POOL_BYTES", raising=False)
    buffers.release()
    yield
    buffers.release()


def test_small_arrays_are_plain_numpy():
    a = buffers.empty((10, 4, 3))
    assert a.base is None and a.shape == (10, 4, 3) and a.dtype == np.float32 and a.flags.writeable


def test_memory_returns_when_the_last_view_dies_and_is_reused():
    a = buffers.empty(BIG)
    assert a.flags.c_contiguous and a.flags.writeable and a.dtype == np.float32 and a.shape == BIG
    a[...] = 7.0
    ptr = a.ctypes.data
    view = a[3:5]
    del a
    gc.collect()
    assert buffers.idle_bytes() == 0 and (view == 7.0).all()     # a view keeps the memory leased
    del view
    assert buffers.idle_bytes() >= int(np.prod(BIG)) * 4
    b = buffers.empty(BIG)
    assert b.ctypes.data == ptr and buffers.idle_bytes() == 0
    c = buffers.empty(BIG)                                        # the pool is empty: a new buffer
    assert c.ctypes.data != ptr


def test_cap_and_disable(monkeypatch):
    monkeypatch.setenv("MPEG4FA_POOL_BYTES", "0")
    a = buffers.empty(BIG)
    assert a.base is None                                         # pooling disabled
    monkeypatch.setenv("MPEG4FA_POOL_BYTES", str(buffers.MIN_BYTES * 2))
    xs = [buffers.empty(BIG) for _ in range(3)]
    del xs
    assert buffers.idle_bytes() <= buffers.MIN_BYTES * 2          # the oldest idle buffers beyond the cap go
    assert buffers.release() > 0 and buffers.idle_bytes() == 0


def test_a_size_far_off_does_not_take_a_pooled_buffer():
    a = buffers.empty((BIG[0] * 2,) + BIG[1:])
    ptr = a.ctypes.data
    del a
    b = buffers.empty(BIG)                                        # half the size: would waste half
    assert b.ctypes.data != ptr


def test_decode_outputs_come_from_the_pool_and_stay_correct():
    n = 3000
    model = FaceModel.from_scene(synthetic_face(n, faps=(3, 4), region=0.5))
    t = buffers.MIN_BYTES // (n * 12) + 2
    st = FapStream.empty(t)
    st.set_fap(3, np.linspace(0, 500, t))
    st.set_fap(4, np.linspace(-300, 300, t))
    first = decode(model, st, range_check="lenient").meshes[0].points
    ref = first.copy()
    ptr = first.ctypes.data
    del first
    again = decode(model, st, range_check="lenient").meshes[0].points
    assert again.ctypes.data == ptr                                # the recycled pages
    np.testing.assert_array_equal(again, ref)                     # every element rewritten


def test_joined_chunks_do_not_keep_the_chunk_points_alive():
    # concat_animations copies the points; its lazily joined weights must not hold the chunks (and their points)
    import weakref

    from mpeg4fa.animate import decode_iter
    from mpeg4fa.animate.decoder import concat_animations

    model = FaceModel.from_scene(synthetic_face(300, faps=(3,), region=0.5))
    st = FapStream.empty(40)
    st.set_fap(3, np.linspace(0, 500, 40))
    chunks = list(decode_iter(model, st, chunk=16, range_check="lenient"))
    refs = [weakref.ref(c.meshes[0].points) for c in chunks]
    joined = concat_animations(chunks)
    del chunks
    gc.collect()
    assert all(r() is None for r in refs)
    w = joined.coords[0].weights                                  # still computable afterwards
    assert w.shape[0] == 40 and joined.meshes[0].points.shape[0] == 40
    np.testing.assert_array_equal(w, decode(model, st, range_check="lenient").coords[0].weights)  # one chunk
