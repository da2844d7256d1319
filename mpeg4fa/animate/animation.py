"""``Animation``: what the decoder produces and every exporter/renderer consumes (nothing else is needed).

Shapes: T frames, N points of a mesh, F triangles, K listed vertices of one morph target.

Two views of the same motion:

* **Baked**: ``meshes[m].points`` (T, N, 3) float32, Face frame, all Transforms applied (D9).
* **Exact FaceDefTables form** (for glTF morph targets / UsdSkel blend shapes):
  ``coords[c]`` holds a deformable Coordinate's local neutral points and its morph targets — one per
  (table, FaceDefMesh entry, interval) — with per-frame weights, so that local points at frame t are
  ``neutral + Σ_j weights[t, j] * targets[j].deltas`` scattered at ``targets[j].indices`` (D3: weight =
  ℓ_j(P_t), deltas = s_f × D[k][j]).  ``transforms[i]`` are the Transform nodes of the faceSceneGraph with
  per-frame TRS after D4; a mesh instance's Face-frame points are
  ``M(transform chain, t) @ local points`` where the chain runs from ``meshes[m].transform`` up through
  ``parent`` links to -1 (the Face frame).
"""

from __future__ import annotations

from collections.abc import Callable

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(eq=False)
class MorphTarget:
    """One (table, FaceDefMesh, interval) basis shape in a Coordinate's local frame.

    name: e.g. ``"fap03_open_jaw_m0_i1"`` or ``"viseme01_PP_m0_i0"`` (FAP name and interval in the name).
    fap_id: 1..68; select: highLevelSelect for FAP 1/2 (else 0); interval: j; lo, hi: I_j, I_{j+1}.
    indices: (K,) int64 vertex indices into the Coordinate's points.
    deltas: (K, 3) float32 model units per unit of overlap length (s_f × D[k][j], D3).
    """

    name: str
    fap_id: int
    select: int
    interval: int
    lo: float
    hi: float
    indices: np.ndarray
    deltas: np.ndarray


class DeformedCoord:
    """One Coordinate node (shared by every IndexedFaceSet instance that USEs it).

    neutral: (N, 3) float32 local neutral points; targets: morph targets; weights: (T, len(targets)) float64.
    ``weights_fn`` (optional): computes the weights when first read (the batch kernel does not need them).
    """

    __slots__ = ("neutral", "targets", "_weights", "_weights_fn")

    def __init__(self, neutral: np.ndarray, targets: list[MorphTarget] | None = None,
                 weights: np.ndarray | None = None, *, weights_fn: Callable[[], np.ndarray] | None = None) -> None:
        self.neutral = neutral
        self.targets = [] if targets is None else targets
        self._weights = weights
        self._weights_fn = weights_fn if weights is None else None

    @property
    def weights(self) -> np.ndarray | None:
        if self._weights is None and self._weights_fn is not None:
            self._weights = self._weights_fn()
            self._weights_fn = None
        return self._weights

    @weights.setter
    def weights(self, value: np.ndarray | None) -> None:
        self._weights, self._weights_fn = value, None

    def __repr__(self) -> str:
        return (f"DeformedCoord(neutral={self.neutral.shape}, targets={len(self.targets)}, "
                f"weights={'lazy' if self._weights is None and self._weights_fn else np.shape(self._weights) if self._weights is not None else None})")


@dataclass(eq=False)
class TransformTrack:
    """A Transform node of the faceSceneGraph, per frame after D4.

    parent: index into ``Animation.transforms`` of the enclosing Transform, -1 for the Face frame.
    center (3,), scale_orientation (4,) axis-angle: static.  translation (T, 3), rotation (T, 4) quaternion
    (x, y, z, w), scale (T, 3): per frame.  matrices(): (T, 4, 4) float64 local matrix T·C·R·SR·S·SR⁻¹·C⁻¹.
    """

    name: str
    parent: int
    center: np.ndarray
    scale_orientation: np.ndarray
    translation: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray
    animated: bool = False


@dataclass(eq=False)
class AnimatedMesh:
    """One IndexedFaceSet instance (document order).

    name: DEF name of the IndexedFaceSet (or of its Shape) or ``mesh<k>``.
    faces: (F, 3) int32 triangles (polygons fan-triangulated, ccw order kept).
    points: (T, N, 3) float32 in the Face frame.
    coord: index into ``Animation.coords``; transform: innermost enclosing Transform (-1 = none).
    color: (3,) float diffuse colour from the Shape's Material, or None.
    vertex_colors: (N, 3) float32 or None; texcoords: (N, 2) float32 or None.
    """

    name: str
    faces: np.ndarray
    points: np.ndarray
    coord: int = -1
    transform: int = -1
    color: np.ndarray | None = None
    vertex_colors: np.ndarray | None = None
    texcoords: np.ndarray | None = None


@dataclass(eq=False)
class Animation:
    """Decoded animation: frame numbers (T,) int64, times (T,) float64 seconds, fps, meshes, and the
    exact form (coords, transforms).  ``warnings`` collects the decoder's diagnostics (D11, D4 scale...).
    ``meta`` carries free-form provenance (model/stream names, options used)."""

    frame_numbers: np.ndarray
    times: np.ndarray
    fps: float
    meshes: list[AnimatedMesh]
    coords: list[DeformedCoord] = field(default_factory=list)
    transforms: list[TransformTrack] = field(default_factory=list)
    warnings: list[Any] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    #: (84, 3) float64 neutral feature points in the Face frame (D12 order), NaN rows where missing; None if
    #: the model has no FDP points.  Renderers frame the camera from these.
    feature_points: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return int(self.frame_numbers.shape[0])

    @property
    def duration(self) -> float:
        return 0.0 if self.n_frames == 0 else float((self.frame_numbers[-1] + 1) / self.fps)

    def check_exact(self, atol: float = 1e-4) -> float:
        """Check that neutral + Σ weights·deltas through the transform chain reproduces ``meshes[m].points``;
        returns the largest difference (``mpeg4fa.animate.exact``)."""
        from .exact import check_exact

        return check_exact(self, atol)
