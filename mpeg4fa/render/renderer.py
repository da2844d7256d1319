"""``Renderer``: an off-screen pyvista/VTK scene of an :class:`~mpeg4fa.animate.animation.Animation`.

One Plotter; meshes that look alike and either all move or all stay still share one PolyData and actor (a
plain static OpenGL poly-data mapper fed directly, no pipeline).  Each frame the points and freshly computed
smooth normals are written in place into the memory of the VTK arrays (never the stale normals pyvista
keeps); a batch whose meshes did not move is not touched, so VTK uploads nothing for it.  Camera framed from
the neutral feature points, three-point lighting, one render and one front-buffer read per frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..animate.animation import AnimatedMesh, Animation
from .camera import CameraSpec, NormalsOperator, frame_camera
from .gl import import_pil, import_pyvista

#: background colour (RGB 0..1): a light grey-blue, so that a dark mouth interior stands out.
BACKGROUND = (0.80, 0.82, 0.85)
#: diffuse colour of a mesh whose model gives none (RGB 0..1).
DEFAULT_SKIN = (0.87, 0.71, 0.60)
#: overlay colour of the feature points (RGB 0..1).
FEATURE_POINT_COLOR = (0.85, 0.05, 0.05)

#: three-point lighting in VTK camera-light coordinates (camera at (0, 0, 1) looking at the origin, +y up):
#: (position, intensity).  Key upper left, fill lower right, rim behind above.
LIGHTS = (((-1.0, 0.8, 1.2), 0.75), ((1.2, -0.2, 1.0), 0.35), ((0.2, 1.0, -1.5), 0.45))


@dataclass
class _Batch:
    """Meshes drawn by one actor.  members: indices into ``Renderer.meshes``; starts: (len(members) + 1,)
    first vertex of each member in the batch; points / normal_view: (N, 3) float32 views of the VTK points and
    normals arrays (vtk_points / vtk_normals)."""

    members: list[int]
    starts: np.ndarray
    poly: Any
    normals: NormalsOperator
    vtk_points: Any
    vtk_normals: Any
    points: np.ndarray
    normal_view: np.ndarray


def _moves(points: np.ndarray, chunk: int = 256) -> bool:
    """Whether any frame of ``points`` (T, N, 3) differs from frame 0 (compared in chunks of frames, so a
    long animation needs no (T, N, 3) temporary)."""
    first = points[:1]
    return any(bool(np.any(points[i:i + chunk] != first)) for i in range(1, len(points), chunk))


def _as_meshes(source: Animation | Sequence[AnimatedMesh]) -> tuple[list[AnimatedMesh], np.ndarray, float,
                                                                     np.ndarray | None, np.ndarray]:
    if isinstance(source, Animation):
        return (list(source.meshes), np.asarray(source.times, np.float64), float(source.fps),
                source.feature_points, np.asarray(source.frame_numbers, np.int64))
    meshes = list(source)
    if not meshes:
        raise ValueError("nothing to render: no meshes")
    n = meshes[0].points.shape[0]
    return meshes, np.arange(n, dtype=np.float64) / 25.0, 25.0, None, np.arange(n, dtype=np.int64)


def _size(size: int | tuple[int, int]) -> tuple[int, int]:
    w, h = (size, size) if isinstance(size, (int, np.integer)) else (int(size[0]), int(size[1]))
    if w < 8 or h < 8 or w > 8192 or h > 8192:
        from ..errors import ValidationError

        raise ValidationError(f"image size {w}x{h} is outside 8..8192 pixels")
    return int(w), int(h)


class Renderer:
    """Off-screen renderer of an animation.

    source: an :class:`Animation` (or a list of :class:`AnimatedMesh`, taken at 25 fps).  size: pixels, an
    int (square) or (width, height).  view: ``"front"``, ``"three-quarter"`` or ``"profile"``.  aa: False
    (fastest), True (MSAA 8) or ``"fxaa"``/``"ssaa"``.  overlay: draw the 84 feature points (bound to their
    nearest vertex of frame 0 so they follow the motion) and, when ``stream`` (a FapStream) is given, the
    transmitted FAP values of each frame.  interpolate: between frame times, blend the two neighbouring frames
    linearly (True) or hold the earlier one (False, the default: one image per decoded record, D6).
    lighting: False renders unlit colours (for pixel tests).  camera: a :class:`CameraSpec` to use instead of
    automatic framing.  cull: back-face culling, True, False or ``"auto"`` (default): on when it changes no
    pixel of the first and of the most deformed frame (a closed, consistently oriented model, as VRML's
    ``solid TRUE`` allows), which halves llvmpipe's rasterising time; off for open or mis-oriented meshes.

    ``frame(t)`` renders the time ``t`` (seconds) and ``frame_index(i)`` the i-th decoded frame, each as an
    (H, W, 3) uint8 array; ``drawn_geometry()`` returns the points and normals VTK holds for each mesh.  Use
    as a context manager or call ``close()``.
    """

    def __init__(self, source: Animation | Sequence[AnimatedMesh], size: int | tuple[int, int] = 512,
                 view: str = "front", aa: bool | str = False, *, overlay: bool = False, stream: Any = None,
                 interpolate: bool = False, lighting: bool = True, background=BACKGROUND,
                 camera: CameraSpec | None = None, cull: bool | str = "auto") -> None:
        self.meshes, self.times, self.fps, self.feature_points, self.frame_numbers = _as_meshes(source)
        self.meshes = [m for m in self.meshes if len(m.faces) and m.points.shape[1]]  # nothing to draw else
        if not self.meshes:
            raise ValueError("nothing to render: no mesh has triangles")
        self.width, self.height = _size(size)
        self.view = view
        self.interpolate = interpolate
        self.overlay = overlay
        self.stream = stream
        if len(self.times) == 0:
            raise ValueError("nothing to render: the animation has no frames")
        for m in self.meshes:
            if m.points.ndim != 3 or m.points.shape[0] != len(self.times) or m.points.shape[2] != 3:
                raise ValueError(f"mesh {m.name!r}: points of shape {m.points.shape}, expected "
                                 f"({len(self.times)}, N, 3)")
        self.camera = camera or self._auto_camera()
        # Clipping range from the bounds of every frame, computed once: VTK's own per-frame reset walks the
        # pipeline of every actor (~4 ms a frame on the default model).  Blended frames stay inside them.
        lo = np.min([m.points.min(axis=(0, 1)) for m in self.meshes], axis=0).astype(np.float64)
        hi = np.max([m.points.max(axis=(0, 1)) for m in self.meshes], axis=0).astype(np.float64)
        pad = 0.05 * float(np.linalg.norm(hi - lo)) + 1e-6
        self._bounds = tuple(float(v) for pair in zip(lo - pad, hi + pad) for v in pair)
        pv = import_pyvista()
        self._pv = pv
        self._pl = pl = pv.Plotter(off_screen=True, window_size=(self.width, self.height), lighting="none")
        # No frustum culler: it asks every actor for its bounds each frame, and VTK computes the bounds of a
        # modified poly data from the points its cells use (a walk over all cells, ~0.3 ms on the default
        # model).  Culling only skips props outside the view, which would draw no pixel anyway.
        pl.renderer.GetCullers().RemoveAllItems()
        pl.set_background(background)
        if aa is False or aa is None:
            pl.disable_anti_aliasing()
        elif aa is True or aa == "msaa":
            pl.enable_anti_aliasing("msaa", multi_samples=8)
        elif aa in ("fxaa", "ssaa"):
            pl.enable_anti_aliasing(aa)
        else:
            raise ValueError(f"aa must be False, True, 'msaa', 'fxaa' or 'ssaa', not {aa!r}")
        self._mesh_actors: list = []
        self._batches = [self._add_batch(members, lighting) for members in self._group_meshes()]
        self._shown: list[np.ndarray | None] = [m.points[0] for m in self.meshes]  # points now in VTK
        self._pixels: Any = None  # VTK array the frame is read back into (allocated on first use)
        self._fp_poly = None
        if overlay and self.feature_points is not None:
            self._bind_feature_points()
        for pos, intensity in LIGHTS:
            pl.add_light(pv.Light(position=pos, focal_point=(0, 0, 0), light_type="camera light",
                                  intensity=intensity))
        self.set_camera(self.camera)
        self._current: tuple[int, int, float] | None = None
        self.culling = self._choose_culling(cull)

    def _set_culling(self, on: bool) -> None:
        for actor in self._mesh_actors:
            actor.prop.backface_culling = on
        self._current = None

    def _most_deformed(self) -> int:
        """Index of the frame (among ≤ 32 evenly spaced) farthest from frame 0."""
        idx = np.unique(np.linspace(0, self.n_frames - 1, min(self.n_frames, 32)).astype(int))
        dist = sum(np.abs(m.points[idx] - m.points[0]).max(axis=(1, 2)) for m in self.meshes)
        return int(idx[int(np.argmax(dist))])

    def _choose_culling(self, cull: bool | str) -> bool:
        if cull not in (True, False, "auto"):
            raise ValueError(f"cull must be True, False or 'auto', not {cull!r}")
        if cull != "auto":
            self._set_culling(bool(cull))
            return bool(cull)
        probes = sorted({0, self._most_deformed()})
        plain = [self._raw((i, i, 0.0)).astype(np.int16) for i in probes]
        self._set_culling(True)
        culled = [self._raw((i, i, 0.0)).astype(np.int16) for i in probes]
        limit = max(2, int(5e-4 * self.width * self.height))
        same = all(int((np.abs(a - b).max(axis=2) > 8).sum()) <= limit for a, b in zip(plain, culled))
        if not same:
            self._set_culling(False)
        return same

    def set_camera(self, camera: CameraSpec) -> None:
        """Use ``camera`` for the following frames."""
        self.camera = camera
        cam = self._pl.camera
        cam.position = tuple(camera.position)
        cam.focal_point = tuple(camera.focal_point)
        cam.up = tuple(camera.view_up)
        cam.view_angle = camera.view_angle
        self._current = None

    # -- construction -------------------------------------------------------------------------------------
    def _auto_camera(self) -> CameraSpec:
        fp = self.feature_points
        aspect = self.width / self.height
        if fp is not None and np.isfinite(fp).all(axis=1).sum() >= 3:
            return frame_camera(fp, fp, self.view, aspect)
        pts = np.concatenate([m.points[0] for m in self.meshes])
        return frame_camera(pts, fp, self.view, aspect)

    def _group_meshes(self) -> list[list[int]]:
        """Mesh indices drawn together as one actor: meshes that look alike (same colour source and colour)
        and either all move or all stay still over the animation.  Each actor costs VTK a fixed amount per
        frame (buffer checks, shader state, a draw call): one actor instead of the default model's 10 saves
        5-10 % of a frame.  A mesh that never moves gets a batch that is never modified, so VTK never uploads
        it again.  Within a batch the meshes keep their order (their triangles are drawn in the sequence
        separate actors would draw them); batches are ordered by their first mesh."""
        groups: dict[tuple, list[int]] = {}
        for k, m in enumerate(self.meshes):
            look = (("rgb", np.shape(m.vertex_colors)[1]) if m.vertex_colors is not None
                    else ("color", self._color(m)))
            groups.setdefault(look + (_moves(m.points),), []).append(k)
        return list(groups.values())

    @staticmethod
    def _color(m: AnimatedMesh) -> tuple[float, float, float]:
        if m.color is None:
            return DEFAULT_SKIN
        r, g, b = (float(c) for c in np.clip(m.color, 0, 1))
        return r, g, b

    def _add_batch(self, members: list[int], lighting: bool) -> _Batch:
        """One PolyData, mapper and actor for the meshes ``members``: points and normals are float32 numpy
        arrays that share memory with the VTK arrays (written in place each frame, then ``Modified()``)."""
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkRenderingCore import vtkPolyDataMapper

        pv = self._pv
        meshes = [self.meshes[k] for k in members]
        sizes = [m.points.shape[1] for m in meshes]
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        pts = np.concatenate([m.points[0] for m in meshes]).astype(np.float32)
        faces = np.concatenate([np.asarray(m.faces, np.int64) + s for m, s in zip(meshes, starts)])
        cells = np.hstack([np.full((len(faces), 1), 3, np.int64), faces]).ravel()
        poly = pv.PolyData(pts, cells)
        normals = NormalsOperator(faces, len(pts))  # meshes share no vertex: each keeps its own normals
        poly.point_data["Normals"] = normals(pts)
        poly.point_data.active_normals_name = "Normals"
        kw: dict[str, Any] = dict(smooth_shading=False, lighting=lighting, ambient=0.18, diffuse=0.85,
                                  specular=0.12, specular_power=20.0, show_scalar_bar=False)
        if meshes[0].vertex_colors is not None:
            vc = np.concatenate([np.clip(np.asarray(m.vertex_colors, np.float64), 0.0, 1.0) for m in meshes])
            poly.point_data["RGB"] = np.round(vc * 255).astype(np.uint8)
            kw.update(scalars="RGB", rgb=True)
        else:
            kw["color"] = self._color(meshes[0])
        actor = self._pl.add_mesh(poly, **kw)
        actor.prop.interpolation = "phong"
        # pyvista's vtkDataSetMapper runs a pipeline update and re-sets a dozen mapper fields every frame;
        # a plain (OpenGL) poly-data mapper with the same settings, fed the data directly and static (no
        # pipeline update: the data are written here, not produced upstream) draws the same pixels.
        mapper = vtkPolyDataMapper()
        mapper.ShallowCopy(actor.GetMapper())
        mapper.SetInputData(poly)
        mapper.SetStatic(True)
        if meshes[0].vertex_colors is not None:  # ShallowCopy does not carry the colour array's name
            mapper.SetScalarModeToUsePointFieldData()
            mapper.SelectColorArray("RGB")
        actor.SetMapper(mapper)
        self._mesh_actors.append(actor)
        vtk_points = poly.GetPoints().GetData()
        vtk_normals = poly.GetPointData().GetNormals()
        return _Batch(members, starts, poly, normals, vtk_points, vtk_normals,
                      vtk_to_numpy(vtk_points), vtk_to_numpy(vtk_normals))

    def _bind_feature_points(self) -> None:
        """Attach each finite feature point to its nearest vertex (any mesh) of frame 0, keeping the offset."""
        from scipy.spatial import cKDTree

        fp = np.asarray(self.feature_points, np.float64)
        ok = np.flatnonzero(np.isfinite(fp).all(axis=1))
        allpts = np.concatenate([m.points[0] for m in self.meshes]).astype(np.float64)
        owner = np.concatenate([np.full(len(m.points[0]), k) for k, m in enumerate(self.meshes)])
        start = np.concatenate([[0], np.cumsum([len(m.points[0]) for m in self.meshes])])
        _, nearest = cKDTree(allpts).query(fp[ok])
        self._fp_bind = (owner[nearest], nearest - start[owner[nearest]], fp[ok] - allpts[nearest])
        pv = self._pv
        self._fp_poly = pv.PolyData(fp[ok].astype(np.float32))
        radius = max(2.0, min(self.width, self.height) / 110.0)
        self._pl.add_mesh(self._fp_poly, color=FEATURE_POINT_COLOR, point_size=2 * radius,
                          render_points_as_spheres=True, lighting=False)

    # -- frames -------------------------------------------------------------------------------------------
    def _locate(self, t: float) -> tuple[int, int, float]:
        if not np.isfinite(t):
            raise ValueError(f"frame time {t} is not finite")
        times = self.times
        i = int(np.searchsorted(times, t + 1e-9, side="right")) - 1
        if i < 0:
            return 0, 0, 0.0
        if i >= len(times) - 1 or not self.interpolate:
            return i, i, 0.0
        w = float((t - times[i]) / (times[i + 1] - times[i]))
        return i, i + 1, min(max(w, 0.0), 1.0)

    def _points(self, k: int, where: tuple[int, int, float]) -> np.ndarray:
        i0, i1, w = where
        p = self.meshes[k].points
        if w == 0.0:
            return p[i0]
        return (1.0 - w) * p[i0] + w * p[i1]

    def _update(self, where: tuple[int, int, float]) -> None:
        if where == self._current:
            return
        for b in self._batches:
            moved = False
            for j, k in enumerate(b.members):
                pts = self._points(k, where)
                shown = self._shown[k]
                if shown is not None and np.array_equal(shown, pts):
                    continue  # this mesh did not move: no copy
                self._shown[k] = pts
                b.points[b.starts[j]:b.starts[j + 1]] = pts  # in place, into VTK's own memory
                moved = True
            if not moved:
                continue  # no upload, no normals
            b.normals(b.points, out=b.normal_view)  # fresh smooth normals from the deformed points
            b.vtk_points.Modified()
            b.vtk_normals.Modified()
            b.poly.GetPoints().Modified()
        if self._fp_poly is not None:
            owner, vert, offset = self._fp_bind
            cur = [self._points(k, where) for k in range(len(self.meshes))]
            self._fp_poly.points[:] = np.array([cur[o][v] for o, v in zip(owner, vert)]) + offset
            self._fp_poly.Modified()
        self._pl.renderer.ResetCameraClippingRange(*self._bounds)
        self._current = where

    def _draw(self) -> None:
        """Render the scene once (pyvista's first render request the first time)."""
        pl = self._pl
        if getattr(pl, "_first_time", False):  # off-screen pyvista renders once on its first image request
            pl.screenshot(return_img=False)
        else:
            pl.render_window.Render()

    def _read(self) -> np.ndarray:
        """The finished frame as (H, W, 3) uint8, rows from the top: one read of the front buffer (what
        pyvista's screenshot reads, already resolved when multisampling) into a reused VTK array."""
        from vtkmodules.util.numpy_support import vtk_to_numpy

        if self._pixels is None:
            from vtkmodules.vtkCommonCore import vtkUnsignedCharArray

            self._pixels = vtkUnsignedCharArray()
        w, h = self.width, self.height
        self._pl.render_window.GetPixelData(0, 0, w - 1, h - 1, 1, self._pixels, 0)
        return vtk_to_numpy(self._pixels).reshape(h, w, 3)[::-1].copy()

    def _raw(self, where: tuple[int, int, float]) -> np.ndarray:
        self._update(where)
        self._draw()
        return self._read()

    def drawn_geometry(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """What VTK draws now, read back from the arrays the actors use: per mesh of ``meshes`` (in order), a
        copy of its (N, 3) float32 points and (N, 3) float32 unit normals."""
        from vtkmodules.util.numpy_support import vtk_to_numpy

        out: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(self.meshes)
        for b in self._batches:
            pts = vtk_to_numpy(b.poly.GetPoints().GetData())
            nrm = vtk_to_numpy(b.poly.GetPointData().GetNormals())
            for j, k in enumerate(b.members):
                lo, hi = b.starts[j], b.starts[j + 1]
                out[k] = (pts[lo:hi].copy(), nrm[lo:hi].copy())
        return out  # type: ignore[return-value]

    def _snapshot(self, where: tuple[int, int, float]) -> np.ndarray:
        img = self._raw(where)
        if self.overlay and self.stream is not None:
            img = self._draw_fap_values(img, where[0] if where[2] < 0.5 else where[1])
        return img

    def frame(self, t: float) -> np.ndarray:
        """Render time ``t`` (seconds, from 0) as an (H, W, 3) uint8 image (times before the first frame show
        the first frame, after the last the last)."""
        return self._snapshot(self._locate(float(t)))

    def frame_index(self, i: int) -> np.ndarray:
        """Render decoded frame ``i`` (0-based index into the animation's frames) as (H, W, 3) uint8."""
        n = len(self.times)
        if not -n <= i < n:
            raise IndexError(f"frame {i} is out of range: the animation has {n} frames (0..{n - 1})")
        i %= n
        return self._snapshot((i, i, 0.0))

    @property
    def n_frames(self) -> int:
        return len(self.times)

    @property
    def duration(self) -> float:
        """Seconds from 0 to one frame past the last frame (the stream's duration)."""
        return float((self.frame_numbers[-1] + 1) / self.fps)

    # -- overlay ------------------------------------------------------------------------------------------
    def _draw_fap_values(self, img: np.ndarray, i: int) -> np.ndarray:
        from .. import spec

        st = self.stream
        rows = np.flatnonzero(np.asarray(st.frame_numbers) == self.frame_numbers[i])
        if len(rows) == 0:
            return img
        r = int(rows[0])
        lines = []
        for f in range(3, 69):
            if st.mask[r, f - 1] and st.values[r, f - 1] != 0:
                lines.append(f"{f:2d} {spec.fap(f).name} {st.values[r, f - 1]:g}")
        if st.mask[r, 0] and st.viseme[r, 0]:
            v = st.viseme[r]
            lines.insert(0, f" 1 viseme {v[0]}/{v[1]} blend {v[2]}")
        if st.mask[r, 1] and (st.expression[r, 0] or st.expression[r, 2]):
            e = st.expression[r]
            lines.insert(0, f" 2 expression {e[0]}:{e[1]} {e[2]}:{e[3]}")
        return draw_text_block(img, [f"frame {self.frame_numbers[i]}"] + lines, corner="top-left",
                               px=max(9, min(img.shape[:2]) // 45), box=(255, 255, 255, 130))

    def close(self) -> None:
        if self._pl is not None:
            self._pl.close()
            self._pl = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _font(px: int):
    _, _, ImageFont = import_pil()
    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow < 10.1: bitmap font only
        return ImageFont.load_default()


def draw_text_block(img: np.ndarray, lines: list[str], corner: str = "top-left", px: int | None = None,
                    color=(20, 20, 20), box=(255, 255, 255, 170)) -> np.ndarray:
    """Draw ``lines`` of text on a translucent box at ``corner`` ("top-left" or "top-center") of an
    (H, W, 3) uint8 image; returns a new image.  Lines that do not fit are summarised as "+k more"."""
    Image, ImageDraw, _ = import_pil()
    h, w = img.shape[:2]
    px = px or max(10, min(w, h) // 24)
    font = _font(px)
    step = int(px * 1.25)
    fit = max(1, (h - 8) // step)
    if len(lines) > fit:
        lines = lines[:fit - 1] + [f"+{len(lines) - fit + 1} more"]
    base = Image.fromarray(img).convert("RGBA")
    layer = Image.new("RGBA", base.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(layer)
    widths = [draw.textlength(s, font=font) for s in lines] or [0]
    bw, bh = int(max(widths)) + 8, step * len(lines) + 6
    x0 = 4 if corner == "top-left" else max(0, (w - bw) // 2)
    draw.rectangle([x0, 4, x0 + bw, 4 + bh], fill=box)
    for k, s in enumerate(lines):
        draw.text((x0 + 4, 6 + k * step), s, font=font, fill=color + (255,))
    return np.asarray(Image.alpha_composite(base, layer).convert("RGB"))
