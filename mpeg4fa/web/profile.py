"""The web profile of a glTF export: at most N morph targets per primitive.

The exact FaceDefTables form (docs/export.md) has one morph target per (table, FaceDefMesh, interval): 425 on
the default model.  three.js keeps morph targets in a WebGL2 texture array, and meshes with more than ~241
targets are drawn invisible on many Android GPUs (mrdoob/three.js#24545; WebGL2 guarantees 256 layers), so
the player's GLB keeps at most ``max_targets`` per Coordinate:

1. exact reductions first: targets the stream never moves are dropped and targets with identical weight
   tracks merged (:func:`mpeg4fa.export.gltf.merge_equal_weights`); when that leaves ≤ N the form stays exact;
2. otherwise a truncated SVD of the displacements.  With the targets' deltas as a sparse (K, 3V) matrix Δ
   (V vertices moved by any target) and their weights W (T, K), the displacements are D = W·Δ (T, 3V).
   For M = WᵀW = RᵀR and G = ΔΔᵀ, the singular values of D are those of R·Δ, whose Gram matrix R·G·Rᵀ is only
   K × K, so D is never formed.  The top k eigenvectors V_k give new targets B = Cᵀ·Δ (C = Rᵀ·V_k, each one a
   combination of the model's targets) with orthogonal rows, and the weights of the least-squares fit
   ω = D·Bᵀ·(B·Bᵀ)⁻¹ = W·G·C·S_k⁻².  ``basis="stream"`` takes W from the stream (the best k-term fit of this
   animation, Eckart–Young); ``basis="model"`` takes W = I (the model's targets at full weight: a basis that
   does not depend on the stream, for a player fed other streams), the weights still fitted to the stream.
   Each new target is scaled so that its weights lie in [−1, 1].

The reconstruction error is measured, not estimated: max and RMS over all frames and moved vertices of
|Σ ω·B − D| (Euclidean, per vertex, in the Coordinate's local model units), with the float32 values written.
Morph normals (optional) are the change of the smooth vertex normals from the neutral mesh to each target at
weight 1 (a linearisation: viewers add and renormalise them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ExportError

#: default most morph targets per primitive (three.js on mobile GPUs: see the module docs).
DEFAULT_MAX_TARGETS = 64
#: the goal for the reconstruction error on the demo stream, millimetres (issue 25).
ERROR_GOAL_MM = 0.1
#: frames per chunk when measuring the error (memory: chunk × 3V float64).
_CHUNK = 256


@dataclass
class CoordProfile:
    """What the profile did to one Coordinate: ``exact`` targets (after splitting signs), ``kept`` targets
    written, ``method`` ("exact", "reduced" or "svd"), ``vertices`` moved, ``error_max``/``error_rms``
    in local model units, ``energy`` fraction of ‖D‖² the kept components hold (1 for exact forms)."""

    coord: int
    exact: int
    kept: int
    method: str
    vertices: int
    error_max: float = 0.0
    error_rms: float = 0.0
    energy: float = 1.0


@dataclass
class WebProfile:
    """``targets``: coord -> (names, indices, deltas, weights, normal_indices, normal_deltas) for
    :func:`mpeg4fa.export.gltf.build`'s ``coord_targets``; ``coords``: one :class:`CoordProfile` each."""

    max_targets: int
    basis: str
    normals: bool
    targets: dict[int, tuple] = field(default_factory=dict)
    coords: list[CoordProfile] = field(default_factory=list)

    @property
    def error_max(self) -> float:
        """Largest reconstruction error over every Coordinate (local model units)."""
        return max((c.error_max for c in self.coords), default=0.0)

    @property
    def targets_max(self) -> int:
        """Most morph targets of one primitive."""
        return max((c.kept for c in self.coords), default=0)

    def as_dict(self, unit_mm: float = 1.0) -> dict[str, Any]:
        """JSON-ready summary; ``unit_mm``: millimetres per model unit."""
        return {"max_targets": self.max_targets, "basis": self.basis, "morph_normals": self.normals,
                "targets_max": self.targets_max, "error_max_mm": self.error_max * unit_mm,
                "coords": [{"coord": c.coord, "exact_targets": c.exact, "targets": c.kept, "method": c.method,
                            "vertices": c.vertices, "error_max_mm": c.error_max * unit_mm,
                            "error_rms_mm": c.error_rms * unit_mm, "energy": c.energy} for c in self.coords]}


def _delta_matrix(idx: list[np.ndarray], dls: list[np.ndarray]) -> tuple[np.ndarray, Any]:
    """The union of moved vertices (V,) and the sparse CSR (K, 3V) matrix of the targets' deltas."""
    from scipy import sparse

    union = np.unique(np.concatenate([np.asarray(i, np.int64) for i in idx]))
    rows, cols, vals = [], [], []
    for j, (i, d) in enumerate(zip(idx, dls)):
        pos = np.searchsorted(union, np.asarray(i, np.int64))
        rows.append(np.full(3 * len(pos), j, np.int64))
        cols.append((3 * pos[:, None] + np.arange(3)).ravel())
        vals.append(np.asarray(d, np.float64).reshape(-1))
    delta = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(len(idx), 3 * len(union)))
    return union, delta


def _truncated_basis(w_basis: np.ndarray | None, gram: np.ndarray, k_max: int
                     ) -> tuple[np.ndarray, np.ndarray, float]:
    """C (K, k) and the squared singular values (k,) of the best rank-k fit of W·Δ, and the energy fraction
    kept.  w_basis: (T, K), or None for the identity; gram: G = ΔΔᵀ (K, K)."""
    from scipy.linalg import eigh

    k_all = gram.shape[0]
    if w_basis is None:
        r = np.eye(k_all)
    elif w_basis.shape[0] >= k_all:
        r = np.asarray(np.linalg.qr(w_basis, mode="r"))           # (K, K), RᵀR = WᵀW
    else:
        r = w_basis                                               # (T, K): already RᵀR = WᵀW
    a = r @ gram @ r.T
    a = (a + a.T) / 2
    n = a.shape[0]
    k = min(k_max, n)
    s2, v = eigh(a, subset_by_index=[n - k, n - 1])               # the k largest only
    s2, v = np.maximum(s2[::-1], 0.0), v[:, ::-1]
    keep = int(np.count_nonzero(s2 > (s2[0] if len(s2) else 0.0) * 1e-14))
    s2, v = s2[:keep], v[:, :keep]
    total = float(np.trace(a))
    energy = float(min(s2.sum() / total, 1.0)) if total > 0 else 1.0
    return r.T @ v, s2, energy


def _measure(w: np.ndarray, delta: Any, omega: np.ndarray, basis: np.ndarray) -> tuple[float, float]:
    """Max and RMS per-vertex error |ω·B − W·Δ| over all frames; w (T, K), omega (T, k), basis (k, 3V)."""
    worst, sq, count = 0.0, 0.0, 0
    dt = delta.T.tocsr()
    for a in range(0, len(w), _CHUNK):
        exact = (dt @ w[a:a + _CHUNK].T).T                          # (t, 3V)
        diff = omega[a:a + _CHUNK].astype(np.float64) @ basis.astype(np.float64) - exact
        err = np.linalg.norm(diff.reshape(len(diff), -1, 3), axis=2)
        worst = max(worst, float(err.max(initial=0.0)))
        sq += float((err ** 2).sum())
        count += err.size
    return worst, (sq / count) ** 0.5 if count else 0.0


def _morph_normals(neutral: np.ndarray, faces: np.ndarray, idx: list[np.ndarray], dls: list[np.ndarray]
                   ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per target: the vertices whose smooth normal changes and the change (n(neutral + target) − n(neutral))."""
    from ..render.camera import vertex_normals

    base = np.asarray(neutral, np.float64)
    n0 = vertex_normals(base, faces).astype(np.float64)
    out_i, out_d = [], []
    for i, d in zip(idx, dls):
        p = base.copy()
        p[i] += d
        dn = vertex_normals(p, faces).astype(np.float64) - n0
        moved = np.flatnonzero(np.abs(dn).max(axis=1) > 1e-6)
        out_i.append(moved)
        out_d.append(dn[moved])
    return out_i, out_d


def web_profile(animation: Any, max_targets: int = DEFAULT_MAX_TARGETS, *, basis: str = "stream",
                normals: bool = False) -> WebProfile:
    """The web profile of ``animation``'s exact form (see the module docs).

    max_targets: most morph targets per Coordinate (≥ 1).  basis: ``"stream"`` or ``"model"``.  normals:
    also compute morph-target normals.  Returns a :class:`WebProfile` (nothing is written).
    """
    from ..export._common import exact_targets, without_missing_exact
    from ..export.gltf import merge_equal_weights

    if max_targets < 1:
        raise ExportError(f"max_targets = {max_targets} must be >= 1")
    if basis not in ("stream", "model"):
        raise ExportError(f"basis must be 'stream' or 'model', not {basis!r}")
    anim = without_missing_exact(animation)
    prof = WebProfile(max_targets, basis, normals)
    used = sorted({m.coord for m in anim.meshes if m.coord >= 0})
    for c in used:
        coord = anim.coords[c]
        names, idx, dls, w = exact_targets(coord, np.float64)
        n_exact = len(names)
        if n_exact == 0:
            continue
        if basis == "stream" or n_exact > max_targets:
            moving = [j for j in range(n_exact) if np.any(w[:, j] != 0)]
            if basis == "stream" and moving:
                names, idx, dls, w = ([names[j] for j in moving], [idx[j] for j in moving],
                                      [dls[j] for j in moving], w[:, moving])
            if len(names) > max_targets and basis == "stream":
                names, idx, dls, w = merge_equal_weights(names, idx, dls, w)
        faces = None
        if normals:
            faces = np.concatenate([np.asarray(x.faces) for x in anim.meshes if x.coord == c])
        if len(names) <= max_targets:
            vert = len(np.unique(np.concatenate(idx))) if idx else 0
            nrm = _morph_normals(coord.neutral, faces, idx, dls) if faces is not None else (None, None)
            prof.targets[c] = (names, idx, [np.asarray(d, np.float32) for d in dls], w.astype(np.float32), *nrm)
            prof.coords.append(CoordProfile(c, n_exact, len(names), "exact" if len(names) == n_exact else "reduced",
                                            vert))
            continue
        union, delta = _delta_matrix(idx, dls)
        gram = (delta @ delta.T).toarray()
        w_basis = w if basis == "stream" else None
        cmat, s2, energy = _truncated_basis(w_basis, gram, max_targets)
        omega = (w @ gram @ cmat) / s2                               # (T, k)
        b = np.asarray((delta.T @ cmat).T)                           # (k, 3V)
        scale = np.abs(omega).max(axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        omega, b = (omega / scale).astype(np.float32), (b * scale[:, None]).astype(np.float32)
        err_max, err_rms = _measure(w, delta, omega, b)
        k = len(s2)
        new_names = [f"web_pc{j:02d}" for j in range(k)]
        new_idx = [union] * k
        new_dls = [b[j].reshape(-1, 3) for j in range(k)]
        nrm = _morph_normals(coord.neutral, faces, new_idx, new_dls) if faces is not None else (None, None)
        prof.targets[c] = (new_names, new_idx, new_dls, omega, *nrm)
        prof.coords.append(CoordProfile(c, n_exact, k, "svd", len(union), err_max, err_rms, energy))
    return prof
