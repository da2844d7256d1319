"""The authoring rig: a face's parts (one IndexedFaceSet each), its 84 feature points and the rigid-part
pivots, plus the region helpers recipes use (lip plane, lip contours, mouth interior).

Coordinates: model units, +x = the face's left, +y up, +z forward (MPEG4-FBA.md §4.2).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import spec
from ..errors import ValidationError
from . import weights as W

#: Transform groups a part can belong to (the scene graph in docs/model.md).
GROUPS = ("head", "jaw", "eye_l", "eye_r", "pupil_l", "pupil_r")


@dataclass
class Part:
    """One IndexedFaceSet: ``vertices`` (n, 3) and ``faces`` (m, 3) int64, optional per-vertex ``colors``
    (n, 3) in 0..1, a Material ``diffuse`` colour, the Transform ``group`` it sits in and a ``role``."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray | None = None
    diffuse: tuple[float, float, float] = (0.8, 0.8, 0.8)
    group: str = "head"
    role: str = "skin"
    texcoords: np.ndarray | None = None
    tex_faces: np.ndarray | None = None


@dataclass
class LidInfo:
    """A generated eyelid shell inside the skin part: vertex indices and their spherical coordinates about
    the eye centre (azimuth measured towards the outer corner, elevation, radius)."""

    upper: bool
    side: int
    index: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    radius: np.ndarray
    centre: np.ndarray
    other_margin: np.ndarray      # neutral margin elevation of the opposite lid at each vertex's azimuth
    own_margin: np.ndarray        # neutral margin elevation of this lid at each vertex's azimuth


@dataclass
class Rig:
    """Everything the table builder needs.  ``points`` (84, 3) in D12 order; ``fp_vertex`` maps a label to
    (part name, vertex index) where the point is a mesh vertex."""

    parts: list[Part]
    points: np.ndarray
    fp_vertex: dict[str, tuple[str, int]] = field(default_factory=dict)
    jaw_pivot: np.ndarray | None = None
    eye_centres: dict[int, np.ndarray] = field(default_factory=dict)
    pupil_centres: dict[int, np.ndarray] = field(default_factory=dict)
    lids: list[LidInfo] = field(default_factory=list)
    mouth_interior: np.ndarray | None = None      # bool per skin vertex (None: estimated)

    def part(self, name: str) -> Part:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    def by_role(self, role: str) -> Part | None:
        for p in self.parts:
            if p.role == role:
                return p
        return None

    @property
    def skin(self) -> Part:
        p = self.by_role("skin")
        if p is None:
            raise ValidationError("the rig has no skin part")
        return p

    def fp(self, label: str) -> np.ndarray:
        if label == "mid":
            return np.zeros(3)
        return self.points[spec.fdp_index(label)]

    def fapu(self) -> dict[str, float]:
        """The five raw FAPU distances (D1) from the feature points; ValidationError if one is not > 0."""
        out = {}
        for name, (a, b, axis) in spec.FAPU_DEFINITIONS.items():
            v = float(self.fp(a)[axis] - self.fp(b)[axis])
            if not v > 0:
                raise ValidationError(
                    f"{name} = {a}.{'xyz'[axis]} - {b}.{'xyz'[axis]} = {v:g} is not positive (feature points "
                    f"{a} [fdp_index {spec.fdp_index(a)}] and {b} [fdp_index {spec.fdp_index(b)}]); +x must "
                    "point to the face's left and +y up (MPEG4-FBA.md §4.2, D1)")
            out[name] = v
        return out


class SkinGeometry:
    """Cached geometry of the skin part used by the recipe weights."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        skin = rig.skin
        self.V = skin.vertices
        self.F = skin.faces
        self.n = len(self.V)
        self.normals = W.vertex_normals(self.V, self.F)
        lab = W.components(self.n, self.F)
        # the main surface: the component holding most feature points (lid shells etc. are separate)
        counts = np.bincount(lab)
        self.main = lab == int(np.argmax(counts))
        for li in rig.lids:
            self.main[li.index] = False
        self.fapu = rig.fapu()
        p = rig.fp
        self.mid = 0.5 * (p("2.2") + p("2.3"))
        a, b = p("2.4") - self.mid, p("2.5") - self.mid
        nrm = np.cross(b, a)
        if nrm[1] < 0:
            nrm = -nrm
        self.lip_normal = nrm / np.linalg.norm(nrm)
        self.side_val = (self.V - self.mid) @ self.lip_normal       # > 0 upper side of the lip plane
        # near the mouth, the side is decided by the surface: a vertex belongs to the lip it is closer to
        # along the mesh (the lips touch only at the corners), not by the plane alone
        mw = self.fapu["MW0"]
        near = np.linalg.norm(self.V - self.mid, axis=1) < 0.75 * mw
        up_seed, lo_seed = self._nearest_main(p("8.1")), self._nearest_main(p("8.2"))
        du, dl = self._graph_dist([up_seed, lo_seed], near)
        decided = near & np.isfinite(du) & np.isfinite(dl)
        self.side_val = np.where(decided, np.where(du < dl, 1.0, -1.0) * np.maximum(np.abs(self.side_val), 1e-3),
                                 self.side_val)
        self._interior = rig.mouth_interior
        # the eye sockets: skin FAPs never move these (they would tear past the eyelids)
        self.eye_zone = np.zeros(self.n, bool)
        irisd0 = self.fapu["IRISD0"]
        for side, label in ((1, "3.5"), (-1, "3.6")):
            c = rig.eye_centres.get(side)
            if c is None:
                c = p(label) - np.array([0.0, 0.0, irisd0])
            self.eye_zone |= np.linalg.norm(self.V - c, axis=1) < 1.45 * irisd0

    @property
    def edges(self) -> np.ndarray:
        """Unique undirected edges (k, 2) of the skin, lower index first."""
        if getattr(self, "_edges", None) is None:
            e = np.concatenate([self.F[:, [0, 1]], self.F[:, [1, 2]], self.F[:, [2, 0]]])
            self._edges = np.unique(np.sort(e, axis=1), axis=0)
        return self._edges

    @property
    def hat_gradients(self) -> np.ndarray:
        """(m, 3, 3): per triangle, the gradient (3-vector) of each corner's linear hat function."""
        if getattr(self, "_hat_grads", None) is None:
            V, F = self.V, self.F
            n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
            a2 = np.einsum("ij,ij->i", n, n)
            out = np.zeros((len(F), 3, 3))
            for i in range(3):
                e = V[F[:, (i + 2) % 3]] - V[F[:, (i + 1) % 3]]        # edge opposite corner i
                out[:, i] = np.cross(n, e) / np.maximum(a2, 1e-30)[:, None]
            self._hat_grads = out
        return self._hat_grads

    def _nearest_main(self, p: np.ndarray) -> int:
        d = np.linalg.norm(self.V - p, axis=1)
        d[~self.main] = np.inf
        return int(np.argmin(d))

    def _graph_dist(self, seeds: list[int], mask: np.ndarray) -> tuple[np.ndarray, ...]:
        """Shortest edge-path lengths from each seed, moving only through ``mask`` vertices."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        e = np.concatenate([self.F[:, [0, 1]], self.F[:, [1, 2]], self.F[:, [2, 0]]])
        e = e[mask[e[:, 0]] & mask[e[:, 1]]]
        w = np.linalg.norm(self.V[e[:, 0]] - self.V[e[:, 1]], axis=1)
        g = coo_matrix((w, (e[:, 0], e[:, 1])), shape=(self.n, self.n)).tocsr()
        d = dijkstra(g, directed=False, indices=seeds)
        return tuple(d)

    def dist(self, label: str) -> np.ndarray:
        return np.linalg.norm(self.V - self.rig.fp(label), axis=1)

    @property
    def interior(self) -> np.ndarray:
        """Vertices inside the mouth (occluded from the front, within the mouth box)."""
        if self._interior is None:
            self._interior = self._estimate_interior()
        return self._interior

    def _estimate_interior(self) -> np.ndarray:
        from scipy.spatial import cKDTree

        mw = self.fapu["MW0"]
        V = self.V
        box = ((np.abs(V[:, 0] - self.mid[0]) < 0.6 * mw) & (np.abs(V[:, 1] - self.mid[1]) < 0.5 * mw)
               & (V[:, 2] < self.mid[2]) & (V[:, 2] > self.mid[2] - 1.2 * mw))
        e = self.V[self.F[:, 0]] - self.V[self.F[:, 1]]
        rad = 2.0 * float(np.median(np.linalg.norm(e, axis=1)))
        tree = cKDTree(V[:, :2])
        out = np.zeros(self.n, bool)
        for i in np.nonzero(box)[0]:
            near = tree.query_ball_point(V[i, :2], rad)
            out[i] = bool(np.any(V[near, 2] > V[i, 2] + 2 * rad))
        return out

    def contour_y(self, labels: list[str]) -> Callable[[np.ndarray], np.ndarray]:
        """y(x) of a lip contour through the listed feature points (linear between them)."""
        pts = np.array([self.rig.fp(lab) for lab in labels])
        order = np.argsort(pts[:, 0])
        xs, ys = pts[order, 0], pts[order, 1]
        return lambda x: np.interp(x, xs, ys)

    def hat(self, labels: list[str], lead: str, min_sigma: float = 0.0) -> np.ndarray:
        """Partition-of-unity weight along x over the listed points (normalised Gaussians, width 0.8 × the
        mean spacing): about 1 at the lead point, small at the others; beyond the outermost points the end
        point's weight continues.  The weights of all points of one list sum to 1 everywhere.  ``min_sigma``
        (model units): a wider Gaussian width (the shared lip groups widen their hats with the amplitude)."""
        xs = np.array([self.rig.fp(lab)[0] for lab in labels])
        order = np.sort(xs)
        spacing = float(np.mean(np.diff(order))) if len(xs) > 1 else 1.0
        sigma = max(0.55 * spacing, min_sigma, 1e-6)
        x = self.V[:, 0]
        # log-sum-exp for stability far from all points
        e = -((x[:, None] - xs[None, :]) / sigma) ** 2
        e -= e.max(axis=1, keepdims=True)
        g = np.exp(e)
        k = labels.index(lead)
        return g[:, k] / g.sum(axis=1)
