"""Rendering speed at 512²: frames per second of the default model (fallback: a ~10k-vertex synthetic head
when this build has no default model or decoder), anti-aliasing off and on (MSAA 8), the full MP4 pipeline
(render + H.264 encode in ffmpeg, overlapped), and a naive reference that rebuilds the mesh actor every frame.

Goal (issue 7): ≥ 50 fps AA off on a 2-core machine; encoding must not dominate (pipeline ≥ 0.8 × render).
Run: ``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow python benchmarks/render.py [MODEL]`` (< 60 s).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpeg4fa.render.gl import set_headless_default  # noqa: E402

set_headless_default()

SIZE = 512
N = 120


def animation():
    """(animation, description): the default model with an opening jaw, or the synthetic head."""
    try:
        import mpeg4fa
        from mpeg4fa.fap.stream import FapStream

        model = mpeg4fa.load_model(sys.argv[1] if len(sys.argv) > 1 else None)
        st = FapStream.empty(N)
        st.set_fap(3, 400 * (0.5 - 0.5 * np.cos(np.linspace(0, 4 * np.pi, N))).astype(np.float32))
        st.set_fap(49, 20000 * np.sin(np.linspace(0, 2 * np.pi, N)).astype(np.float32))
        anim = mpeg4fa.decode(model, st, exact=False)
        what = f"default model ({sum(m.points.shape[1] for m in anim.meshes)} vertices)"
    except Exception as exc:  # no default model / decoder in this build
        from mpeg4fa.render.synthetic import synthetic_head

        anim = synthetic_head(jaw=0.5 - 0.5 * np.cos(np.linspace(0, 4 * np.pi, N)),
                              yaw=0.2 * np.sin(np.linspace(0, 2 * np.pi, N)), resolution=72)
        what = (f"synthetic head ({sum(m.points.shape[1] for m in anim.meshes)} vertices; "
                f"default model unavailable: {type(exc).__name__})")
    return anim, what


def fps_renderer(anim, aa) -> tuple[float, float, bool]:
    """(frames per second wall clock, CPU ms per frame of this process, all threads; culling on)."""
    from mpeg4fa.render import Renderer

    with Renderer(anim, size=SIZE, aa=aa) as r:
        r.frame_index(0)  # warm-up (shader compilation)
        c, t = time.process_time(), time.perf_counter()
        for i in range(N):
            r.frame_index(i)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        return N / wall, 1000 * cpu / N, r.culling


def fps_naive(anim) -> float:
    """Rebuild PolyData + actor (pyvista smooth shading) each frame: what a first attempt would do."""
    import pyvista as pv

    pl = pv.Plotter(off_screen=True, window_size=(SIZE, SIZE))
    pl.disable_anti_aliasing()
    cells = [np.hstack([np.full((len(m.faces), 1), 3), m.faces]).ravel() for m in anim.meshes]
    n = N // 3
    t = time.perf_counter()
    for i in range(n):
        pl.clear()
        for m, c in zip(anim.meshes, cells):
            pl.add_mesh(pv.PolyData(m.points[i].copy(), c), color="tan", smooth_shading=True)
        pl.render()
        pl.screenshot(return_img=True)
    pl.close()
    return n / (time.perf_counter() - t)


def fps_video(anim) -> tuple[float, float, float]:
    """MP4 pipeline: (steady frames per second, start-up seconds, MB).  Start-up (renderer, culling probe,
    ffmpeg start, finishing the file) is measured with a 1-frame video and taken out of the rate."""
    from mpeg4fa.animate.animation import AnimatedMesh, Animation
    from mpeg4fa.render import render_video

    def first(k: int) -> Animation:
        return Animation(anim.frame_numbers[:k], anim.times[:k], anim.fps,
                         [AnimatedMesh(m.name, m.faces, m.points[:k], color=m.color,
                                       vertex_colors=m.vertex_colors) for m in anim.meshes],
                         feature_points=anim.feature_points)

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "bench.mp4"
        t = time.perf_counter()
        render_video(first(1), out, size=SIZE)
        setup = time.perf_counter() - t
        t = time.perf_counter()
        n = render_video(anim, out, size=SIZE)
        dt = time.perf_counter() - t
        return (n - 1) / max(dt - setup, 1e-9), setup, out.stat().st_size / 1e6


def main() -> None:
    anim, what = animation()
    print(f"render benchmark, {SIZE}x{SIZE}, {N} frames, {what}")
    load = os.getloadavg()[0]
    off, off_cpu, culled = fps_renderer(anim, False)
    on, on_cpu, _ = fps_renderer(anim, True)
    naive = fps_naive(anim)
    video, setup, mb = fps_video(anim)
    print(f"  load average at start {load:.1f} on {os.cpu_count()} cores (other jobs slow every figure down)")
    print(f"  AA off (render + readback + normals):  {off:6.1f} fps  ({1000 / off:5.1f} ms/frame, CPU {off_cpu:5.1f} ms"
          f" all threads; culling {'on' if culled else 'off'})  goal >= 50: {'ok' if off >= 50 else 'MISSED'}")
    print(f"  AA on (MSAA 8):                        {on:6.1f} fps  ({1000 / on:5.1f} ms/frame, CPU {on_cpu:5.1f} ms)"
          f"  {on / off:.2f}x AA off")
    print(f"  naive (rebuild actor each frame):      {naive:6.1f} fps  -> in-place update is {off / naive:.1f}x faster")
    print(f"  MP4 pipeline (render + H.264, AA off): {video:6.1f} fps  = {video / off:.2f}x render only"
          f"  (encode {'does not dominate' if video >= 0.8 * off else 'DOMINATES'}); start-up {setup:.2f} s; "
          f"{mb:.2f} MB")


if __name__ == "__main__":
    main()
