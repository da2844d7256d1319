"""A synthetic test head (no face model needed): a sphere with a mouth slit over a dark box-shaped cavity,
a pyramid nose, and feature points placed on it.  Used by the render tests and as the benchmark fallback.

Face frame (D9): +x the face's left, +y up, +z forward; radius 10 model units, centred at the origin.
"""

from __future__ import annotations

import numpy as np

from .. import spec
from ..animate.animation import AnimatedMesh, Animation

RADIUS = 10.0
#: the mouth slit, |x| < MOUTH_HALF_WIDTH and MOUTH_LOW < y < MOUTH_HIGH on the front (z > 0) of the sphere.
MOUTH_HALF_WIDTH, MOUTH_LOW, MOUTH_HIGH = 3.5, -4.9, -4.1
MOUTH_COLOR = (0.22, 0.04, 0.05)


def uv_sphere(n_lat: int, n_lon: int, radius: float = RADIUS) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) float32 points and (F, 3) int32 ccw-outward triangles of a latitude/longitude sphere."""
    lat = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]  # without the poles
    lon = np.linspace(0.0, 2 * np.pi, n_lon, endpoint=False)
    th, ph = np.meshgrid(lat, lon, indexing="ij")
    ring = np.stack([np.sin(th) * np.sin(ph), np.cos(th), np.sin(th) * np.cos(ph)], -1).reshape(-1, 3)
    pts = np.vstack([[0, 1, 0], ring, [0, -1, 0]]) * radius
    n_ring = n_lat - 1
    idx = 1 + np.arange(n_ring * n_lon).reshape(n_ring, n_lon)
    nxt = np.roll(idx, -1, axis=1)
    tris = [np.stack([np.zeros(n_lon, int), idx[0], nxt[0]], 1)]
    a, b, c, d = idx[:-1], nxt[:-1], idx[1:], nxt[1:]
    tris.append(np.stack([a, c, d], -1).reshape(-1, 3))
    tris.append(np.stack([a, d, b], -1).reshape(-1, 3))
    last = len(pts) - 1
    tris.append(np.stack([np.full(n_lon, last), nxt[-1], idx[-1]], 1))
    faces = np.vstack(tris)
    # orient outward: the triangle normal must point away from the centre
    p = pts[faces]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", nrm, p.mean(1)) < 0
    faces[flip] = faces[flip][:, ::-1]
    return pts.astype(np.float32), faces.astype(np.int32)


def box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """(8, 3) corners and (12, 3) outward triangles of an axis-aligned box."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    pts = lo + c * (hi - lo)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris: list[tuple[int, int, int]] = []
    for a, b, cc, d in quads:
        tris += [(a, b, cc), (a, cc, d)]
    faces = np.array(tris)
    p = pts[faces]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", nrm, p.mean(1) - pts.mean(0)) < 0
    faces[flip] = faces[flip][:, ::-1]
    return pts.astype(np.float32), faces.astype(np.int32)


def feature_points() -> np.ndarray:
    """(84, 3) feature points of the synthetic head (NaN rows for points it does not place)."""
    fp = np.full((spec.N_FEATURE_POINTS, 3), np.nan)
    z = lambda x, y: float(np.sqrt(max(RADIUS ** 2 - x * x - y * y, 0.0)))  # noqa: E731
    place = {"3.5": (3.0, 2.0), "3.6": (-3.0, 2.0), "3.1": (3.0, 2.6), "3.2": (-3.0, 2.6), "3.3": (3.0, 1.4),
             "3.4": (-3.0, 1.4), "2.1": (0.0, -8.6), "2.2": (0.0, -4.1), "2.3": (0.0, -4.9),
             "8.3": (MOUTH_HALF_WIDTH, -4.5), "8.4": (-MOUTH_HALF_WIDTH, -4.5), "9.15": (0.0, -1.0),
             "4.1": (1.5, 4.0), "4.2": (-1.5, 4.0), "11.1": (0.0, 7.5)}
    for label, (x, y) in place.items():
        fp[spec.fdp_index(label)] = (x, y, z(x, y))
    fp[spec.fdp_index("9.3")] = (0.0, -1.0, RADIUS + 1.5)
    fp[spec.fdp_index("10.9")] = (RADIUS, 0.0, 0.0)
    fp[spec.fdp_index("10.10")] = (-RADIUS, 0.0, 0.0)
    fp[spec.fdp_index("11.4")] = (0.0, RADIUS, 0.0)
    return fp


def _rot_y(p: np.ndarray, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    out = p.copy()
    out[..., 0] = c * p[..., 0] + s * p[..., 2]
    out[..., 2] = -s * p[..., 0] + c * p[..., 2]
    return out


def synthetic_head(jaw: np.ndarray | float = 0.0, yaw: np.ndarray | float = 0.0, fps: float = 25.0,
                   resolution: int = 48, n_frames: int | None = None) -> Animation:
    """An :class:`Animation` of the synthetic head.

    jaw: (T,) opening in [0, 1] (1 pulls the lower lip 3 units down, opening the slit over the dark cavity).
    yaw: (T,) head yaw in radians (positive turns the face to its left, +z towards +x, like FAP 49).
    resolution: latitude rings (longitudes = 2 × resolution; ~2·res² vertices; 72 gives ~10k).
    """
    jaw = np.atleast_1d(np.asarray(jaw, np.float64))
    yaw = np.atleast_1d(np.asarray(yaw, np.float64))
    t = max(len(jaw), len(yaw), n_frames or 1)
    jaw = np.broadcast_to(jaw, (t,)) if len(jaw) == 1 else jaw
    yaw = np.broadcast_to(yaw, (t,)) if len(yaw) == 1 else yaw
    sp, sf = uv_sphere(resolution, 2 * resolution)
    tri = sp[sf]
    cen = tri.mean(1)
    # every triangle whose vertical span overlaps the slit (so coarse spheres get a slit too)
    in_mouth = (np.abs(cen[:, 0]) < MOUTH_HALF_WIDTH) & (tri[:, :, 1].min(1) < MOUTH_HIGH) & (
        tri[:, :, 1].max(1) > MOUTH_LOW) & (cen[:, 2] > 0)
    sf = sf[~in_mouth]
    lower = (sp[:, 1] < MOUTH_LOW + 0.4) & (sp[:, 2] > 2.0)
    fall = np.clip((sp[:, 2] - 2.0) / 4.0, 0.0, 1.0) * np.clip((sp[:, 1] + 10.0) / 5.0, 0.0, 1.0)
    fall = np.where(lower, fall, 0.0)
    bp, bf = box((-MOUTH_HALF_WIDTH - 0.2, -7.0, 2.5), (MOUTH_HALF_WIDTH + 0.2, -3.5, 5.8))  # inside the sphere
    npts = np.empty((t, len(sp), 3), np.float32)
    nose_p = np.array([[0.0, -1.0, RADIUS + 1.5], [-1.0, -2.0, 9.6], [1.0, -2.0, 9.6], [0.0, 1.5, 9.7]],
                      np.float32)
    nose_f = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1]], np.int32)
    hp = np.empty((t, 4, 3), np.float32)
    mp = np.empty((t, 8, 3), np.float32)
    for k in range(t):
        p = sp.astype(np.float64).copy()
        p[:, 1] -= 3.0 * jaw[k] * fall
        npts[k] = _rot_y(p, yaw[k])
        hp[k] = _rot_y(nose_p.astype(np.float64), yaw[k])
        mp[k] = _rot_y(bp.astype(np.float64), yaw[k])
    meshes = [
        AnimatedMesh("head", sf.astype(np.int32), npts, color=np.array(spec_skin())),
        AnimatedMesh("nose", nose_f, hp, color=np.array(spec_skin())),
        AnimatedMesh("mouth", bf, mp, color=np.array(MOUTH_COLOR)),
    ]
    frames = np.arange(t, dtype=np.int64)
    return Animation(frame_numbers=frames, times=frames / fps, fps=fps, meshes=meshes,
                     feature_points=feature_points(), meta={"model": "synthetic"})


def spec_skin() -> tuple[float, float, float]:
    return (0.87, 0.71, 0.60)


def _rows(a: np.ndarray, fmt: str = "%.6g") -> str:
    return ", ".join(" ".join(fmt % v for v in r) for r in np.asarray(a).tolist())


def synthetic_head_vrml(resolution: int = 24) -> str:
    """VRML97 text of the synthetic head as a real face model: a ``Transform DEF Head`` holding the sphere
    skin, the nose and the dark mouth box; an 84-point FDP (points the head does not place sit at the nose
    tip); FAP 3 open_jaw as a FaceDefMesh pulling the lower lip down (P = 1024 moves it MNS0 = 3.1 units)
    and FAP 49 head_yaw as a FaceDefTransform rotating Head about +y (D4).  For end-to-end tests of the
    parser → decoder → renderer path without the default model."""
    a = synthetic_head(resolution=resolution)
    head, nose, mouth = a.meshes
    fp = feature_points()
    fp[~np.isfinite(fp).all(1)] = (0.0, -1.0, RADIUS + 1.5)
    p0 = head.points[0].astype(np.float64)
    lower = (p0[:, 1] < MOUTH_LOW + 0.4) & (p0[:, 2] > 2.0)
    fall = np.clip((p0[:, 2] - 2.0) / 4.0, 0, 1) * np.clip((p0[:, 1] + 10.0) / 5.0, 0, 1)
    idx = np.flatnonzero(lower & (fall > 0))
    # D3: Δ = MNS × P × D with MNS = MNS0/1024, MNS0 = 9.15.y − 2.2.y = 3.1 (D1)
    disp = np.zeros((len(idx), 3))
    disp[:, 1] = -fall[idx]

    def shape(m, color):
        return (f"DEF {m.name.upper()}_SHAPE Shape {{ appearance Appearance {{ material Material {{ diffuseColor {_rows([color])} }} }} "
                f"geometry DEF {m.name.upper()} IndexedFaceSet {{ creaseAngle 3 coord Coordinate {{ point [ "
                f"{_rows(m.points[0])} ] }} coordIndex [ "
                + " ".join(f"{i} {j} {k} -1" for i, j, k in m.faces.tolist()) + " ] } }")

    return f"""#VRML V2.0 utf8
Face {{
  fdp FDP {{
    featurePointsCoord Coordinate {{ point [ {_rows(fp)} ] }}
    faceDefTables [
      FaceDefTables {{ fapID 49 faceDefTransform [ FaceDefTransform {{
        faceSceneGraphNode DEF Head Transform {{ children [
          {shape(head, spec_skin())}
          {shape(nose, spec_skin())}
          {shape(mouth, MOUTH_COLOR)}
        ] }}
        fieldId 1 rotationDef 0 1 0 1 }} ] }}
      FaceDefTables {{ fapID 3 faceDefMesh [ FaceDefMesh {{ faceSceneGraphNode USE HEAD_SHAPE
        intervalBorders [ 0 1024 ] coordIndex [ {" ".join(map(str, idx.tolist()))} ]
        displacements [ {_rows(disp)} ] }} ] }}
    ]
    faceSceneGraph [ USE Head ]
  }}
}}
"""
