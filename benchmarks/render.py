"""Rendering speed at 512²: frames per second of the default model (fallback: a ~10k-vertex synthetic head
when this build has no default model or decoder), anti-aliasing off and on (MSAA 8), the full MP4 pipeline
(render + H.264 encode in ffmpeg, overlapped), and a naive reference that rebuilds the mesh actor every frame.

Goal (issue 7): ≥ 50 fps AA off on a 2-core machine; encoding must not dominate (pipeline ≥ 0.8 × render).
Also printed: the per-frame parts (update / draw / read) and the previous design (one pyvista actor per mesh)
measured in the same run.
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
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import describe  # noqa: E402
from _record import record  # noqa: E402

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
        from mpeg4fa.testing.heads import synthetic_head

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


def breakdown(anim) -> dict[str, float]:
    """CPU-side wall time per AA-off frame (ms): update (points + normals into the VTK arrays), draw (VTK
    render incl. buffer upload and llvmpipe rasterising), read (front-buffer read + flip)."""
    from mpeg4fa.render import Renderer

    parts = {"update": 0.0, "draw": 0.0, "read": 0.0}
    with Renderer(anim, size=SIZE, aa=False) as r:
        r.frame_index(0)
        for i in range(N):
            t0 = time.perf_counter()
            r._update((i, i, 0.0))
            t1 = time.perf_counter()
            r._draw()
            t2 = time.perf_counter()
            r._read()
            t3 = time.perf_counter()
            parts["update"] += t1 - t0
            parts["draw"] += t2 - t1
            parts["read"] += t3 - t2
        b = r._batches[0]
        t = time.perf_counter()
        for _ in range(N):
            b.normals(b.points, out=b.normal_view)
        parts["normals"] = time.perf_counter() - t
        parts["actors"] = len(r._batches)
    return {k: (1000 * v / N if k != "actors" else v) for k, v in parts.items()}


def fps_per_mesh_actors(anim) -> float:
    """The previous design: one pyvista actor (vtkDataSetMapper) per mesh, points and normals written in
    place, pyvista screenshot per frame (same picture, same culling and clipping range)."""
    import pyvista as pv

    from mpeg4fa.render.camera import NormalsOperator
    from mpeg4fa.render.renderer import LIGHTS, Renderer

    with Renderer(anim, size=SIZE, aa=False) as ref:
        cam, bounds, cull = ref.camera, ref._bounds, ref.culling
    pl = pv.Plotter(off_screen=True, window_size=(SIZE, SIZE), lighting="none")
    pl.disable_anti_aliasing()
    polys = []
    for m in anim.meshes:
        poly = pv.PolyData(m.points[0].copy(), np.hstack([np.full((len(m.faces), 1), 3), m.faces]).ravel())
        op = NormalsOperator(m.faces, m.points.shape[1])
        poly.point_data["Normals"] = op(m.points[0])
        poly.point_data.active_normals_name = "Normals"
        kw = dict(color=(0.87, 0.71, 0.60))
        if m.vertex_colors is not None:
            poly.point_data["RGB"] = np.round(np.clip(m.vertex_colors, 0, 1) * 255).astype(np.uint8)
            kw = dict(scalars="RGB", rgb=True)
        actor = pl.add_mesh(poly, smooth_shading=False, ambient=0.18, diffuse=0.85, specular=0.12,
                            specular_power=20.0, show_scalar_bar=False, **kw)
        actor.prop.interpolation = "phong"
        actor.prop.backface_culling = cull
        polys.append((poly, op, m))
    for pos, intensity in LIGHTS:
        pl.add_light(pv.Light(position=pos, focal_point=(0, 0, 0), light_type="camera light", intensity=intensity))
    pl.camera.position, pl.camera.focal_point = tuple(cam.position), tuple(cam.focal_point)
    pl.camera.up, pl.camera.view_angle = tuple(cam.view_up), cam.view_angle

    def frame(i: int) -> None:
        for poly, op, m in polys:
            poly.points[:] = m.points[i]
            poly.point_data["Normals"][:] = op(m.points[i])
            poly.GetPointData().GetNormals().Modified()
        pl.renderer.ResetCameraClippingRange(*bounds)
        pl.render()
        pl.screenshot(return_img=True)

    frame(0)
    t = time.perf_counter()
    for i in range(N):
        frame(i)
    dt = time.perf_counter() - t
    pl.close()
    return N / dt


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


def fps_video(anim) -> tuple[float, float, float, float]:
    """MP4 pipeline: (steady frames per second, start-up seconds, MB, ffmpeg's share of the CPU time of the
    whole run).  Start-up (renderer, culling probe, ffmpeg start, finishing the file) is measured with a
    1-frame video and taken out of the rate.  The CPU share does not depend on other jobs: it says whether
    encoding or rendering is the work of the MP4 path."""
    import resource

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
        child = resource.getrusage(resource.RUSAGE_CHILDREN)
        c, t = time.process_time(), time.perf_counter()
        n = render_video(anim, out, size=SIZE)
        dt, own = time.perf_counter() - t, time.process_time() - c
        done = resource.getrusage(resource.RUSAGE_CHILDREN)
        enc = (done.ru_utime + done.ru_stime) - (child.ru_utime + child.ru_stime)
        return (n - 1) / max(dt - setup, 1e-9), setup, out.stat().st_size / 1e6, enc / max(enc + own, 1e-9)


def main() -> None:
    anim, what = animation()
    print(describe())
    print(f"render benchmark, {SIZE}x{SIZE}, {N} frames, {what}")
    load = os.getloadavg()[0]
    # The machine may be shared: the AA-off rate and the MP4 rate are each the better of two runs, taken
    # alternately, so that a burst of other work does not decide the encode ratio.
    runs = []
    for _ in range(2):
        runs.append((fps_renderer(anim, False), fps_video(anim)))
    (off, off_cpu, culled), _ = max(runs, key=lambda r: r[0][0])
    _, (video, setup, mb, enc_share) = max(runs, key=lambda r: r[1][0])
    parts = breakdown(anim)
    per_mesh = fps_per_mesh_actors(anim)
    on, on_cpu, _ = fps_renderer(anim, True)
    naive = fps_naive(anim)
    print(f"  load average at start {load:.1f}, at end {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
          " (other jobs slow every figure down)")
    print(f"  AA off (render + readback + normals):  {off:6.1f} fps  ({1000 / off:5.1f} ms/frame, CPU {off_cpu:5.1f} ms"
          f" all threads; culling {'on' if culled else 'off'})  goal >= 50: {'ok' if off >= 50 else 'MISSED'}")
    print(f"    per frame: update {parts['update']:.2f} ms (normals {parts['normals']:.2f}),"
          f" draw {parts['draw']:.2f} ms, read {parts['read']:.2f} ms;"
          f" {parts['actors']} actor(s) for {len(anim.meshes)} meshes")
    print(f"  previous design (1 pyvista actor/mesh): {per_mesh:6.1f} fps  -> batched static mappers are "
          f"{off / per_mesh:.2f}x faster")
    print(f"  AA on (MSAA 8):                        {on:6.1f} fps  ({1000 / on:5.1f} ms/frame, CPU {on_cpu:5.1f} ms)"
          f"  {on / off:.2f}x AA off")
    print(f"  naive (rebuild actor each frame):      {naive:6.1f} fps  -> in-place update is {off / naive:.1f}x faster")
    print(f"  MP4 pipeline (render + H.264, AA off): {video:6.1f} fps  = {video / off:.2f}x render only;"
          f" ffmpeg {100 * enc_share:.0f} % of the CPU time (encode "
          f"{'does not dominate' if enc_share < 0.5 else 'DOMINATES'}); start-up {setup:.2f} s; {mb:.2f} MB")
    g = f"{SIZE}², {what}"
    record("render", f"AA off (update + normals + render + readback), {g}", off, "fps", goal=">= 50",
           detail=f"{1000 / off:.1f} ms/frame, CPU {off_cpu:.1f} ms all threads; update {parts['update']:.2f} ms, "
           f"draw {parts['draw']:.2f} ms, read {parts['read']:.2f} ms", summary=True)
    record("render", "previous design (one pyvista actor per mesh)", per_mesh, "fps",
           detail=f"batched static mappers {off / per_mesh:.2f}× faster")
    record("render", "AA on (MSAA 8)", on, "fps", detail=f"{1000 / on:.1f} ms/frame, CPU {on_cpu:.1f} ms; "
           f"{on / off:.2f}× AA off")
    record("render", "naive: rebuild the actor every frame", naive, "fps",
           detail=f"in-place update {off / naive:.1f}× faster")
    record("render", "MP4 pipeline (render + H.264, AA off) vs render only", video / off, "× render only",
           goal=">= 0.8", detail=f"{video:.1f} fps; ffmpeg {100 * enc_share:.0f} % of the CPU time; start-up "
           f"{setup:.2f} s", fmt=".2f")
    record("render", "ffmpeg's share of the MP4 run's CPU time", 100 * enc_share, "%", goal="< 50", fmt=".0f")


if __name__ == "__main__":
    main()
