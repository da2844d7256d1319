"""Issue 20: the kernel's variants (forced, each against the numpy path), tile sizes from the caches, the measured
``backend="auto"`` (calibration cached per CPU and version), ``mpeg4fa bench`` and the backend in decode's JSON;
the single-frame path with and without the kernel."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _support import optional

from mpeg4fa import decode
from mpeg4fa.animate import calibrate, kernel
from mpeg4fa.animate.plan import plan_for
from mpeg4fa.errors import UnsupportedError
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import FaceModel, load_model
from mpeg4fa.testing.faces import synthetic_face

CLI = Path(sys.executable).with_name("mpeg4fa")


@pytest.fixture
def needs_kernel_built():
    """The compiled kernel: a skip without it, a failure under MPEG4FA_REQUIRE=kernel (or all)."""
    if not kernel.available():
        optional("kernel", f"compiled kernel not built: {kernel.unavailable_reason()}")


needs_kernel = pytest.mark.usefixtures("needs_kernel_built")


def _stream(seed: int, t: int, faps=range(3, 69), lo=-600, hi=600) -> FapStream:
    rng = np.random.default_rng(seed)
    s = FapStream.empty(t, 25.0)
    for f in faps:
        s.set_fap(f, rng.integers(lo, hi, t).astype(float))
    return s


def _independent(model: FaceModel, stream: FapStream) -> np.ndarray:
    """Face-frame points of mesh 0 (no Transforms) as a float64 sum over the tables, written here (D3)."""
    from mpeg4fa.animate.decoder import _defaults, prepare

    cp = plan_for(model).coords[0]
    amp, _ = prepare(model, stream, _defaults(range_check="lenient"))
    w = cp.lengths(amp) * cp.scale
    out = np.tile(np.asarray(cp.neutral, np.float64).reshape(-1), (stream.n_frames, 1))
    for j, (idx, d) in enumerate(zip(cp.target_indices, cp.target_disp)):
        for c in range(3):
            out[:, 3 * np.asarray(idx) + c] += w[:, j:j + 1] * np.asarray(d)[None, :, c]
    return out.reshape(stream.n_frames, -1, 3)


@needs_kernel
@pytest.mark.parametrize("variant", ["generic", "avx2", "avx512"])
@pytest.mark.parametrize("n", [333, 1040])
def test_each_variant_forced_agrees_with_numpy_and_an_independent_sum(variant, n, monkeypatch):
    if variant not in kernel.variants():
        with pytest.raises(UnsupportedError, match="does not run on this CPU"):
            kernel._variant_number(variant)
        pytest.skip(f"this CPU does not run the {variant} variant ({kernel.variants()})")
    model = FaceModel.from_scene(synthetic_face(n, faps=(3, 4, 19, 31, 48, 51), region=0.3, seed=n))
    st = _stream(n, 53, faps=(3, 4, 19, 31, 48, 51))
    want = _independent(model, st)
    numpy_pts = decode(model, st, backend="numpy", range_check="lenient", exact=False).meshes[0].points
    monkeypatch.setenv("MPEG4FA_KERNEL_VARIANT", variant)
    assert calibrate.preferred()[0] == variant
    got = decode(model, st, backend="kernel", range_check="lenient", exact=False)
    assert got.meta["kernel_variant"] == variant
    np.testing.assert_allclose(got.meshes[0].points, numpy_pts, atol=2e-5, rtol=1e-5)
    np.testing.assert_allclose(got.meshes[0].points, want, atol=2e-5, rtol=1e-5)


@needs_kernel
def test_tile_sizes_change_nothing_and_come_from_the_caches():
    model = FaceModel.from_scene(synthetic_face(700, faps=(3, 5, 19), region=0.5, seed=2))
    kd = plan_for(model).kernel_data(0)
    from mpeg4fa.animate.decoder import _defaults, prepare

    amp, _ = prepare(model, _stream(2, 70, faps=(3, 5, 19)), _defaults(range_check="lenient"))
    outs = []
    for tiles in (None, (16, 1), (64, 3), (4096, 64), (100, 200)):      # odd sizes are rounded / clamped
        out = np.full((70, 3 * 700), np.nan, np.float32)
        kd.fill(out, amp, 2, tiles=tiles)
        outs.append(out)
    for o in outs[1:]:
        np.testing.assert_array_equal(o, outs[0])
    # the formula of kernel.tile_sizes: a super-block's weights in a quarter of L2, a tile's pairs in half of it
    vc, sb = kernel.tile_sizes(264, 26.4, {"L1d": 32768, "L2": 512 * 1024, "L3": 2 ** 25})
    assert sb == (512 * 1024 // 4) // (264 * 64) and vc % 16 == 0 and vc * 26.4 * 16 <= 512 * 1024 // 2 < (vc + 16) * 26.4 * 16
    big = kernel.tile_sizes(264, 26.4, {"L1d": 49152, "L2": 2 * 1024 ** 2, "L3": 2 ** 25})
    assert big[0] > vc and big[1] > sb
    caches = kernel.cache_sizes()
    assert set(caches) == {"L1d", "L2", "L3"} and all(v > 0 for v in caches.values())
    l2 = Path("/sys/devices/system/cpu/cpu0/cache/index2/size")
    if l2.exists() and (l2.parent / "level").read_text().strip() == "2":
        assert caches["L2"] == int(l2.read_text().strip().rstrip("K")) * 1024


@needs_kernel
def test_variants_and_streaming_levels_name_what_the_cpu_has():
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    have = kernel.variants()
    assert have[0] == "generic"
    if "avx2" in have:
        assert " avx2" in flags and kernel.stream_bits("avx2") == 256
    if "avx512" in have:
        assert "avx512f" in flags and kernel.stream_bits("avx512") == 512
    assert kernel.stream_bits("generic") == 0
    assert kernel.best_variant() == have[-1]
    with pytest.raises(ValueError, match="unknown kernel variant"):
        kernel._variant_number("sse9")


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("MPEG4FA_CACHE_DIR", str(tmp_path / "cache"))
    calibrate.forget()
    yield tmp_path / "cache"
    calibrate.forget()


def test_calibration_is_measured_once_cached_per_cpu_and_version_and_remeasured_on_request(cache_dir):
    got = calibrate.calibrate()
    path = calibrate.cache_path()
    assert path.parent == cache_dir and path.is_file()
    on_disk = json.loads(path.read_text())
    assert on_disk["backend"] == got["backend"] and on_disk["measured"] == got["measured"]
    # the choice is the fastest candidate measured (so never slower than the slower backend beyond the noise)
    times = got["times_ms"]
    fastest = min(times, key=times.get)
    assert got["backend"] == ("numpy" if fastest == "numpy" else "kernel")
    if got["backend"] == "kernel":
        assert fastest == f"kernel/{got['variant']}" + ("/stream" if got["stream"] else "")
    assert times[fastest] <= min(times.values())
    assert got["cpu"]["model"] and "L2" in got["cpu"]["caches"] and got["seconds"] < 30
    # a new process would read the file: forget this process's copy, nothing is measured again
    calibrate.forget()
    again = calibrate.calibrate()
    assert again["measured"] == got["measured"]
    # force=True measures again and replaces the file
    import time

    time.sleep(1.1)
    fresh = calibrate.calibrate(force=True)
    assert fresh["measured"] != got["measured"]
    assert json.loads(path.read_text())["measured"] == fresh["measured"]


def test_auto_uses_the_calibrated_backend_and_short_decodes_do_not_calibrate(cache_dir, monkeypatch):
    model = FaceModel.from_scene(synthetic_face(300, faps=(3, 4), region=0.4))
    short = _stream(1, 20, faps=(3, 4))
    a = decode(model, short, range_check="lenient")
    assert not calibrate.cache_path().exists()               # 20 frames < MIN_FRAMES: nothing measured
    assert a.meta["backend"] == ("kernel" if kernel.available() else "numpy")
    # a cached choice is what auto runs, whatever it is
    path = calibrate.cache_path()
    path.parent.mkdir(parents=True)
    for backend in (["numpy", "kernel"] if kernel.available() else ["numpy"]):
        calibrate.forget()
        fake = {"backend": backend, "variant": kernel.best_variant(), "stream": False, "reason": "test"}
        path.write_text(json.dumps(fake))
        got = decode(model, _stream(2, 300, faps=(3, 4)), range_check="lenient", exact=False)
        assert got.meta["backend"] == backend
    # MPEG4FA_CALIBRATE=0 and no cache: the static rule, not measured
    calibrate.forget()
    path.unlink()
    monkeypatch.setenv("MPEG4FA_CALIBRATE", "0")
    assert calibrate.choice(10_000)["measured"] is None and not path.exists()


def test_bench_quick_prints_the_choice_and_why(cache_dir):
    env = dict(os.environ, MPEG4FA_CACHE_DIR=str(cache_dir))
    r = subprocess.run([str(CLI), "bench", "--quick"], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert 'backend="auto" runs:' in r.stdout and "why:" in r.stdout and "CPU:" in r.stdout
    assert "numpy" in r.stdout and "L2" in r.stdout
    r = subprocess.run([str(CLI), "bench", "--quick", "--json"], capture_output=True, text=True, env=env,
                       timeout=120)
    data = json.loads(r.stdout)
    assert data["calibration"]["backend"] in ("kernel", "numpy")
    assert Path(data["cache"]).is_file()


def test_decode_json_names_the_backend_that_ran(tmp_path, cache_dir):
    from mpeg4fa.fap import write_fap

    write_fap(_stream(3, 30, faps=range(3, 20), lo=-300, hi=300), tmp_path / "s.fap")
    env = dict(os.environ, MPEG4FA_CACHE_DIR=str(cache_dir))
    for b in ["numpy", "auto"] + (["kernel"] if kernel.available() else []):
        r = subprocess.run([str(CLI), "decode", str(tmp_path / "s.fap"), "-o", str(tmp_path / f"{b}.npz"),
                            "--backend", b, "--json", "--no-progress", "--range-check", "lenient"],
                           capture_output=True, text=True, env=env, timeout=120)
        assert r.returncode == 0, r.stderr
        got = json.loads(r.stdout)
        assert got["backend"] in ("kernel", "numpy")
        if b != "auto":
            assert got["backend"] == b
        if got["backend"] == "kernel":
            assert got["kernel_variant"] in kernel.variants()


def test_deform_with_and_without_the_kernel_agrees_with_a_decode_on_the_default_model():
    from mpeg4fa.animate.single import FramePlan

    model = load_model()
    rng = np.random.default_rng(20)
    values = {f: float(v) for f, v in zip(range(3, 69), rng.uniform(-400, 400, 66).round())}
    got = model.deform(values)
    st = FapStream.empty(1, 25.0)
    for f, v in values.items():
        st.set_fap(f, np.array([v]))
    want = decode(model, st, backend="numpy", range_check="lenient", exact=False)
    plan = plan_for(model)
    saved = kernel._lib, kernel._lib_error                 # the numpy single-frame path (no kernel built)
    try:
        kernel._lib, kernel._lib_error = None, "test"
        numpy_only = FramePlan(plan)
    finally:
        kernel._lib, kernel._lib_error = saved
    from mpeg4fa.animate.decoder import _frame_amplitudes

    amp = _frame_amplitudes(values, "raw")
    for p, q, m, r in zip(got, numpy_only.deform(amp), want.meshes, model.meshes):
        scale = float(np.abs(m.points[0]).max()) + 1
        np.testing.assert_allclose(p, m.points[0], atol=2e-5 * scale, err_msg=r.name)
        np.testing.assert_allclose(q, m.points[0], atol=2e-5 * scale, err_msg=r.name)


def test_deform_of_the_default_model_is_interactive():
    # issue 20: all 66 FAPs in < 1 ms on the default model (20,711 vertices, 6 Transforms); here a loose bound
    # (the CPU time, best of many, on a shared machine): the benchmark prints the real figure
    import time

    model = load_model()
    rng = np.random.default_rng(7)
    values = {f: float(v) for f, v in zip(range(3, 69), rng.uniform(-450, 450, 66).round())}
    model.deform(values)
    best = float("inf")
    for _ in range(30):
        t0 = time.thread_time()
        model.deform(values)
        best = min(best, time.thread_time() - t0)
    assert best < 5e-3
