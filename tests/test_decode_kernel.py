"""The compiled batch kernel (mpeg4fa/animate/_fill.c) against the numpy GEMM path and an independent sum (D3, D9).

The kernel is built at install time when a C compiler is present.  Without it these tests skip with the reason,
unless ``MPEG4FA_REQUIRE_KERNEL=1`` (set by .ci/run), where a missing kernel is a failure.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mpeg4fa import decode, load_model, spec
from mpeg4fa.animate import kernel
from mpeg4fa.animate.plan import plan_for
from mpeg4fa.animate.reference import ell
from mpeg4fa.errors import UnsupportedError, ValidationError
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel
from mpeg4fa.testing.faces import (D1_POINTS, face_def_mesh, face_def_tables, face_scene, feature_points_array,
                                 indexed_face_set, shape, synthetic_face, transform)

if not kernel.available():
    from _support import optional

    optional("kernel", f"compiled kernel not available: {kernel.unavailable_reason()}", allow_module_level=True)

HS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _stream(rng, t, faps=range(3, 69), lo=-900, hi=900):
    s = FapStream.empty(t, 25.0)
    for f in faps:
        s.set_fap(f, rng.integers(lo, hi, t).astype(float))
    return s


def _independent(scene_tables, neutral, stream, fapu_scale):
    """Σ over tables of s_f·ℓ_j(P)·D_j written here from the FaceDefMesh fields (D3), float64."""
    t = stream.n_frames
    out = np.broadcast_to(neutral, (t,) + neutral.shape).astype(np.float64).copy()
    for fap, borders, idx, disp in scene_tables:
        p = stream.values[:, fap - 1].astype(np.float64)
        d = np.asarray(disp, np.float64).reshape(len(idx), len(borders) - 1, 3)
        n_int = len(borders) - 1
        for j in range(n_int):
            lo = -np.inf if j == 0 else float(borders[j])            # outer intervals extrapolate (D3)
            hi = np.inf if j == n_int - 1 else float(borders[j + 1])
            w = np.array([ell(float(pp), lo, hi) for pp in p]) * fapu_scale[fap]
            out[:, idx] += w[:, None, None] * d[None, :, j]
    return out


@pytest.mark.parametrize("t", [1, 15, 16, 17, 40])
def test_kernel_equals_an_independent_sum_for_any_frame_count(t):
    # frame counts around the 16-lane block size (the last block is partial; rows beyond T are never written)
    rng = np.random.default_rng(t)
    scene = synthetic_face(300, faps=(3, 4, 19, 31, 48), intervals=4, region=0.3, seed=t)
    model = FaceModel.from_scene(scene)
    stream = _stream(rng, t, faps=(3, 4, 19, 31, 48))
    tabs = []
    for tab in scene.find("FaceDefTables"):
        fap = int(tab.fields["fapID"])
        for m in tab.fields["faceDefMesh"]:
            tabs.append((fap, m.fields["intervalBorders"], m.fields["coordIndex"], m.fields["displacements"]))
    scale = {f: spec.AU if spec.fap(f).units == "AU" else model.fapu[spec.fap(f).units + "0"] / 1024.0
             for f in (3, 4, 19, 31, 48)}
    want = _independent(tabs, model.coords[0].neutral, stream, scale)
    got = decode(model, stream, backend="kernel", range_check="lenient").meshes[0].points
    assert got.shape == want.shape and got.dtype == np.float32
    np.testing.assert_allclose(got, want, atol=2e-5, rtol=1e-5)


def test_kernel_equals_numpy_on_the_default_model_with_transforms():
    # the default model has animated chains (jaw, eyes, head) and several meshes; every FAP at random values
    model = load_model()
    stream = _stream(np.random.default_rng(5), 37, lo=-500, hi=500)
    a = decode(model, stream, backend="kernel", range_check="lenient", exact=False)
    b = decode(model, stream, backend="numpy", range_check="lenient", exact=False)
    assert len(a.meshes) == len(b.meshes) > 1
    for ma, mb in zip(a.meshes, b.meshes):
        np.testing.assert_allclose(ma.points, mb.points, atol=2e-5, rtol=1e-5)


def test_static_rotated_transform_is_folded_into_the_kernel_data():
    # D9: a mesh under a static rotation/scale: displacements are rotated with the points
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    ifs = indexed_face_set(pts, [0, 1, 2, -1, 1, 3, 2, -1], def_name="Skin")
    tab = face_def_tables(31, meshes=[face_def_mesh(ifs, [0, 1000], [1, 3], [[0, 1, 0], [0, 0, 1]])])
    root = transform([shape(ifs)], rotation=(0, 0, 1, np.pi / 2), scale=(2, 2, 2), translation=(5, 0, 0))
    model = FaceModel.from_scene(face_scene(feature_points_array(D1_POINTS), [tab], [root]))
    s = FapStream.empty(3)
    s.set_fap(31, [0.0, 512.0, 1024.0])
    got = decode(model, s, backend="kernel", range_check="lenient").meshes[0].points
    u = model.fapu["ENS0"] / 1024.0
    # rotation by 90° about z: (x, y, z) → (−y, x, z), then ×2, then +(5, 0, 0)
    for k, p in enumerate([0.0, 512.0, 1024.0]):
        v1 = pts[1] + p * u * np.array([0, 1, 0])
        v3 = pts[3] + p * u * np.array([0, 0, 1])
        for v, local in ((1, v1), (3, v3)):
            want = 2 * np.array([-local[1], local[0], local[2]]) + [5, 0, 0]
            np.testing.assert_allclose(got[k, v], want, atol=1e-5)


@HS
@given(seed=st.integers(0, 10_000), t=st.integers(1, 70), n_threads=st.integers(1, 4))
def test_threads_and_blocks_give_identical_results(seed, t, n_threads):
    # each output element is computed by the same sequence of float32 operations whatever the thread split
    model = FaceModel.from_scene(synthetic_face(200, faps=(3, 5, 6), region=0.5, seed=seed % 5))
    stream = _stream(np.random.default_rng(seed), t, faps=(3, 5, 6))
    pl = plan_for(model)
    kd = pl.kernel_data(0)
    cp = pl.coords[0]
    from mpeg4fa.animate.decoder import _defaults, prepare

    amp, _ = prepare(model, stream, _defaults(range_check="lenient"))
    one = np.full((t, 3 * 200), np.nan, np.float32)
    many = np.full((t, 3 * 200), np.nan, np.float32)
    kd.fill(one, amp, 1)
    kd.fill(many, amp, n_threads)
    assert np.isfinite(one).all()
    np.testing.assert_array_equal(one, many)
    # and the same numbers as a float64 sum over the (vertex, target) pairs of the numpy weights, written here
    w = cp.lengths(amp) * cp.scale
    want = np.tile(cp.neutral.reshape(-1), (t, 1)).astype(np.float64)
    for j, (idx, d) in enumerate(zip(cp.target_indices, cp.target_disp)):
        for c in range(3):
            want[:, 3 * idx + c] += w[:, j:j + 1] * d[None, :, c]
    np.testing.assert_allclose(one, want, atol=1e-5)


def test_strided_rows_write_only_their_columns():
    model = FaceModel.from_scene(synthetic_face(100, faps=(3,), region=1.0))
    decode(model, FapStream.empty(1), backend="kernel")
    pl = plan_for(model)
    kd = pl.kernel_data(0)
    big = np.full((20, 3 * 100 + 7), -1.0, np.float32)
    from mpeg4fa.animate.decoder import _defaults, prepare

    amp, _ = prepare(model, _stream(np.random.default_rng(4), 20, faps=(3,)), _defaults(range_check="lenient"))
    kd.fill(big[:, 3:3 + 300], amp)
    assert (big[:, :3] == -1).all() and (big[:, 303:] == -1).all() and np.isfinite(big).all()
    with pytest.raises(ValueError, match="contiguous rows"):
        kd.fill(np.zeros((20, 30), np.float32), amp)


def test_backend_option_is_checked_and_a_missing_kernel_is_reported(monkeypatch):
    model = FaceModel.from_scene(synthetic_face(50, faps=(3,)))
    with pytest.raises(ValidationError, match="backend must be one of"):
        decode(model, FapStream.empty(1), backend="gpu")
    monkeypatch.setattr(kernel, "_lib", None)
    monkeypatch.setattr(kernel, "_lib_error", "the C kernel was not built (test)")
    with pytest.raises(UnsupportedError, match="not built .test.; use backend='numpy'"):
        decode(model, FapStream.empty(1), backend="kernel")
    # auto falls back to numpy with the same result as an explicit numpy decode
    s = _stream(np.random.default_rng(1), 5, faps=(3,))
    a = decode(model, s, range_check="lenient")
    b = decode(model, s, backend="numpy", range_check="lenient")
    np.testing.assert_array_equal(a.meshes[0].points, b.meshes[0].points)


def test_thread_count_from_the_environment(monkeypatch):
    monkeypatch.setenv("MPEG4FA_THREADS", "3")
    assert kernel.threads() == 3
    monkeypatch.setenv("MPEG4FA_THREADS", "zero")
    assert kernel.threads() >= 1


def test_cli_backend_flag_gives_the_same_file_and_says_which_ran(tmp_path, capsys):
    import json

    from mpeg4fa.cli import main
    from mpeg4fa.export.npz import read
    from mpeg4fa.fap import write_fap

    stream = _stream(np.random.default_rng(3), 20, faps=range(3, 20), lo=-300, hi=300)
    write_fap(stream, tmp_path / "s.fap")
    outs = {}
    for b in ("kernel", "numpy"):
        out = tmp_path / f"{b}.npz"
        assert main(["decode", str(tmp_path / "s.fap"), "-o", str(out), "--backend", b, "--json",
                     "--no-progress", "--range-check", "lenient"]) == 0
        assert json.loads(capsys.readouterr().out)["backend"] == b
        outs[b] = read(out)
    assert list(outs["kernel"]["mesh_names"]) == list(outs["numpy"]["mesh_names"])
    for k in outs["numpy"]:
        if k.startswith("points_"):
            np.testing.assert_allclose(outs["kernel"][k], outs["numpy"][k], atol=2e-5, rtol=1e-5)


def test_a_forked_child_decodes_after_the_parent_used_the_thread_pool():
    # the child has none of the parent's worker threads: it must start its own (not wait for ghosts)
    import multiprocessing as mp

    model = FaceModel.from_scene(synthetic_face(400, faps=(3, 4), region=0.5))
    stream = _stream(np.random.default_rng(2), 64, faps=(3, 4))
    want = decode(model, stream, backend="kernel", range_check="lenient").meshes[0].points   # pool in use
    ctx = mp.get_context("fork")
    q = ctx.Queue()

    def child():
        q.put(decode(model, stream, backend="kernel", range_check="lenient").meshes[0].points)

    p = ctx.Process(target=child)
    p.start()
    try:
        got = q.get(timeout=60)
        p.join(timeout=60)
    finally:
        if p.is_alive():          # a hung child must not outlive the test
            p.kill()
    assert p.exitcode == 0
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("offset", [0, 1, 4, 8, 13])
def test_streaming_and_plain_stores_give_the_sum_at_any_row_alignment(offset):
    # 1040 vertices (a multiple of 16, more than two 512-vertex tiles) written into rows a multiple of 16 floats
    # apart at every alignment: groups of 16 vertices are transposed and streamed from the first 64-byte
    # boundary on (the head and the partial last block element by element); plain stores must agree bit for bit
    n, t = 1040, 37
    model = FaceModel.from_scene(synthetic_face(n, faps=(3, 19, 31, 48), region=0.4, seed=offset))
    decode(model, FapStream.empty(1), backend="kernel")
    pl = plan_for(model)
    kd, cp = pl.kernel_data(0), pl.coords[0]
    from mpeg4fa.animate.decoder import _defaults, prepare

    amp, _ = prepare(model, _stream(np.random.default_rng(offset), t, faps=(3, 19, 31, 48)),
                     _defaults(range_check="lenient"))
    w = cp.lengths(amp) * cp.scale
    want = np.tile(cp.neutral.reshape(-1), (t, 1)).astype(np.float64)
    for j, (idx, d) in enumerate(zip(cp.target_indices, cp.target_disp)):
        for c in range(3):
            want[:, 3 * idx + c] += w[:, j:j + 1] * d[None, :, c]
    row = 3 * n + 32                                    # a multiple of 16 floats
    for variant in kernel.variants():        # every variant this CPU runs, forced (issue 20)
        results = []
        for stream in (True, False):         # streaming stores where the variant has them, plain stores
            for n_threads in (1, 2):
                big = np.full((t, row), -7.0, np.float32)
                kd.fill(big[:, offset:offset + 3 * n], amp, n_threads, stream=stream, variant=variant)
                assert (big[:, :offset] == -7).all() and (big[:, offset + 3 * n:] == -7).all()
                np.testing.assert_allclose(big[:, offset:offset + 3 * n], want, atol=1e-5)
                results.append(big)
        for r in results[1:]:
            np.testing.assert_array_equal(r, results[0])


def test_stream_level_names_what_the_cpu_has():
    # 2 = AVX-512 streaming stores, 1 = AVX2, 0 = plain stores; the reported level is one the CPU has
    level = kernel.stream_level()
    assert level in (0, 1, 2)
    flags = open("/proc/cpuinfo").read() if os.path.exists("/proc/cpuinfo") else ""
    if level == 2:
        assert "avx512f" in flags
    if level == 1:
        assert "avx2" in flags


def test_the_portable_build_without_clones_or_streaming_gives_the_same_numbers(tmp_path, monkeypatch):
    # what a non-x86 machine or another compiler builds: no target_clones, no streaming stores (plain transposed
    # stores): compiled here from the same source with both switched off, it must give the same output
    import ctypes
    import shutil
    import subprocess
    from pathlib import Path

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        from _support import optional

        optional("kernel", "no C compiler to build the portable variant")
    src = Path(kernel.__file__).with_name("_fill.c")
    if not src.exists():
        src = Path(__file__).resolve().parents[1] / "mpeg4fa" / "animate" / "_fill.c"
    so = tmp_path / "_fill_portable.so"
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-DMPEG4FA_NO_SIMD_VARIANTS", str(src), "-o",
                    str(so)], check=True, capture_output=True)
    n, t = 1040, 37
    model = FaceModel.from_scene(synthetic_face(n, faps=(3, 19, 31), region=0.4, seed=3))
    decode(model, FapStream.empty(1), backend="kernel")
    pl = plan_for(model)
    kd = pl.kernel_data(0)
    from mpeg4fa.animate.decoder import _defaults, prepare

    amp, _ = prepare(model, _stream(np.random.default_rng(3), t, faps=(3, 19, 31)), _defaults(range_check="lenient"))
    want = np.empty((t, 3 * n), np.float32)
    kd.fill(want, amp, 2)
    lib = ctypes.CDLL(str(so))
    p, i = ctypes.c_void_p, ctypes.c_int64
    lib.mpeg4fa_fill_amp.argtypes = [p, i, i, p, i, i, p, p, p, p, p, p, p, p, p, p, p, i, i, i, i, i, i, i]
    lib.mpeg4fa_fill_amp.restype = None
    for name in ("scratch_per_target", "stream_level", "version", "variants", "best_variant", "max_superblock"):
        getattr(lib, f"mpeg4fa_fill_{name}").restype = ctypes.c_int64
    for name in ("variant_lanes", "stream_bits"):
        getattr(lib, f"mpeg4fa_fill_{name}").restype = ctypes.c_int64
        getattr(lib, f"mpeg4fa_fill_{name}").argtypes = [i]
    assert lib.mpeg4fa_fill_stream_level() == 0 and lib.mpeg4fa_fill_version() == kernel.KERNEL_VERSION
    assert lib.mpeg4fa_fill_variants() == 1 << 1                # the baseline variant alone
    monkeypatch.setattr(kernel, "_lib", lib)
    got = np.full((t, 3 * n), np.nan, np.float32)
    kd.fill(got, amp, 2, variant="generic")
    np.testing.assert_allclose(got, want, atol=1e-5)
