"""The single-frame path (``FaceModel.deform`` / :func:`mpeg4fa.animate.deform_frame`, D3–D5, D9): one frame's
channel amplitudes → per mesh instance (N, 3) float32 Face-frame points, for interactive use and the validator.

Per Coordinate the morph targets are laid out target-major (vertex indices and raw D of each target, one after
the other), so a frame costs only the targets whose weight s_f·ℓ_j(P) is non-zero in it: the compiled kernel's
``mpeg4fa_deform_frame`` (``_fill.c``) adds them in double precision; without the kernel, numpy (per-entry adds
or one sparse product over the tables, whichever the cost model says).  Transforms moved by the frame get their
affine from plain floats (no small-array overhead), the others keep their neutral one.
"""

from __future__ import annotations

import ctypes
import math
from typing import Any

import numpy as np

from ..errors import ValidationError
from ..model import tables as _tab

_EYE = np.eye(3)


class FramePlan:
    """What one frame needs from a :class:`~mpeg4fa.animate.plan._Plan`, built on the first ``deform``."""

    def __init__(self, plan: Any) -> None:
        from . import kernel as _kernel

        self.plan = plan
        model = plan.model
        self.lib = _kernel.load()
        self.coords: list[dict[str, Any]] = []
        # every Coordinate's targets in one table, so a frame's weights are one numpy pass (D3, D5)
        with_t = [cp for cp in plan.coords if cp.n_t]

        def cat(xs: list[np.ndarray], dt: Any) -> np.ndarray:
            return np.concatenate(xs).astype(dt) if xs else np.zeros(0, dt)

        self.ch0 = cat([cp.ch0 for cp in with_t], np.int64)
        self.ch1 = cat([cp.ch1 for cp in with_t], np.int64)
        self.lo = cat([cp.lo for cp in with_t], np.float64)
        self.hi = cat([cp.hi for cp in with_t], np.float64)
        self.c0 = cat([cp._clip0 for cp in with_t], np.float64)
        self.scale = cat([cp.scale for cp in with_t], np.float64)
        self.two = np.flatnonzero(self.ch1 != _tab.N_CHANNELS)
        self.w = np.zeros(self.ch0.shape[0], np.float64)       # the frame's weights (written by weights())
        start = 0
        for c, cp in enumerate(plan.coords):
            n = cp.neutral.shape[0]
            entry: dict[str, Any] = {"n_t": cp.n_t, "neutral": np.ascontiguousarray(cp.neutral, np.float32),
                                     "t0": start}
            start += cp.n_t
            if cp.n_t and self.lib is not None:
                sizes = np.array([i.shape[0] for i in cp.target_indices], np.int64)
                off = np.zeros(cp.n_t + 1, np.int64)
                np.cumsum(sizes, out=off[1:])
                entry.update(off=off, idx=np.concatenate(cp.target_indices).astype(np.int32),
                             d=np.ascontiguousarray(np.concatenate([np.asarray(d, np.float64).reshape(-1, 3)
                                                                    for d in cp.target_disp]), np.float32),
                             acc=np.empty(3 * n, np.float64))
                # the C call's fixed arguments (pointers of arrays this plan keeps alive)
                vp = ctypes.c_void_p
                entry["args"] = (vp(entry["neutral"].ctypes.data), 3 * n, vp(entry["acc"].ctypes.data), cp.n_t,
                                 vp(self.w.ctypes.data + 8 * entry["t0"]), vp(off.ctypes.data),
                                 vp(entry["idx"].ctypes.data), vp(entry["d"].ctypes.data))
            elif cp.n_t:
                entry["numpy"] = _DeformCoord(cp, model.targets[c])
            self.coords.append(entry)
        self.neutral_affine = [tr.affine() for tr in model.transforms]
        # per mesh instance: its static affine as a (12,) double (row-major linear part, offset), None when it is
        # the identity, or "animated" when a Transform of its chain has ops
        self.mesh_affine: list[Any] = []
        for mi, m in enumerate(model.meshes):
            aff = plan._static_affine[mi]
            if aff is None:
                self.mesh_affine.append("animated")
            elif np.array_equal(aff[0], _EYE) and not np.any(aff[1]):
                self.mesh_affine.append(None)
            else:
                self.mesh_affine.append(_pack(aff))
        # Transform instances with ops: (index, node id, ops, neutral fields as floats for _scalar_fields)
        self.node_ops = [(k, id(tr.node), plan.node_ops[id(tr.node)],
                          (tuple(map(float, tr.rotation_quat)), tuple(map(float, tr.scale)),
                           tuple(map(float, tr.translation))))
                         for k, tr in enumerate(model.transforms) if plan.node_ops.get(id(tr.node))]

    def weights(self, amp: np.ndarray) -> np.ndarray:
        """(Σ n_t,) float64 s_f·ℓ_j(P) of every target of every Coordinate for one frame (D3, D5)."""
        row = amp[0]
        w = self.w
        np.clip(row[self.ch0], self.lo, self.hi, out=w)
        w -= self.c0
        two = self.two
        if two.size:
            w[two] += np.clip(row[self.ch1[two]], self.lo[two], self.hi[two]) - self.c0[two]
        w *= self.scale
        return w

    def _local(self, amp: np.ndarray) -> tuple[list[np.ndarray], set[int]]:
        """Per Coordinate (N, 3) float32 local points of the frame, and the Coordinates with a non-finite one."""
        out = []
        bad: set[int] = set()
        w_all = self.weights(amp)
        p = ctypes.c_void_p
        for c, e in enumerate(self.coords):
            if not e["n_t"]:
                out.append(e["neutral"].copy())
                continue
            w = w_all[e["t0"]:e["t0"] + e["n_t"]]
            if "numpy" in e:
                pts = e["neutral"].copy()
                e["numpy"].add_to(pts, w)
                out.append(pts)
                continue
            pts = np.empty_like(e["neutral"])
            if self.lib.mpeg4fa_deform_frame(p(pts.ctypes.data), *e["args"]):
                bad.add(c)
            out.append(pts)
        return out, bad

    def _apply(self, pts: np.ndarray, m12: np.ndarray, copy: bool) -> tuple[np.ndarray, bool]:
        """pts (N, 3) float32 through the affine m12 (in place unless ``copy``), and whether a result is not
        finite."""
        if self.lib is not None:
            out = np.empty_like(pts) if copy else pts
            p = ctypes.c_void_p
            bad = self.lib.mpeg4fa_affine_points(p(out.ctypes.data), p(pts.ctypes.data), pts.shape[0],
                                                 p(m12.ctypes.data))
            return out, bool(bad)
        lin, off = m12[:9].reshape(3, 3), m12[9:]
        out = (pts @ lin.T.astype(np.float32) + off.astype(np.float32)).astype(np.float32)
        return out, not np.isfinite(out.sum(dtype=np.float64))

    def deform(self, amp: np.ndarray) -> list[np.ndarray]:
        """amp (1, N_CHANNELS + 1) → per mesh instance (N, 3) float32 Face-frame points; points beyond the
        float32 range are a ValidationError (issue #29)."""
        plan = self.plan
        model = plan.model
        with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
            local, bad_coords = self._local(amp)
            row = amp[0]
            affine = self.neutral_affine
            moved: dict[int, tuple[np.ndarray, np.ndarray]] = {}
            done: dict[int, tuple[np.ndarray, np.ndarray] | None] = {}
            for k, key, ops, neutral in self.node_ops:
                if key not in done:
                    tr = model.transforms[k]
                    fields = _scalar_fields(neutral, ops, row)
                    done[key] = None if fields is None else _trs_scalar(fields, tr.center, tr.scale_orientation)
                trs = done[key]
                if trs is not None:
                    moved[k] = trs
            chains: dict[tuple[int, ...], np.ndarray | None] = {(): None}
            out: list[np.ndarray] = []
            used: set[int] = set()
            bad: list[str] = []
            check = self.lib is None
            for mi, m in enumerate(model.meshes):
                aff = self.mesh_affine[mi]
                if isinstance(aff, str):          # "animated"
                    aff = self._chain(m.chain, chains, moved, affine)
                p = local[m.coord]
                if aff is not None:
                    p, nonfinite = self._apply(p, aff, copy=m.coord in used)
                else:
                    nonfinite = m.coord in bad_coords or (check and not np.isfinite(p.sum(dtype=np.float64)))
                    if m.coord in used:
                        p = p.copy()
                if nonfinite:
                    bad.append(m.name)
                used.add(m.coord)
                out.append(p)
        if bad:
            raise ValidationError(f"the points of mesh {bad[0]} leave the float32 range (the FAP values are too "
                                  f"large for this model's tables; D10: no non-finite number)", model.source)
        return out

    def _chain(self, chain: tuple[int, ...], chains: dict, moved: dict, affine: list) -> np.ndarray | None:
        """The frame's packed affine of a Transform chain (outermost first), prefixes memoised in ``chains``;
        None for the identity."""
        if chain in chains:
            return chains[chain]
        outer = self._chain(chain[:-1], chains, moved, affine)
        li, oi = moved.get(chain[-1]) or affine[chain[-1]]
        if outer is None:
            lin, off = li, oi
        else:
            lo_, oo = outer[:9].reshape(3, 3), outer[9:]
            lin, off = lo_ @ li, lo_ @ oi + oo
        got = None if (np.array_equal(lin, _EYE) and not off.any()) else _pack((lin, off))
        chains[chain] = got
        return got


def _pack(aff: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(12,) float64: the row-major (3, 3) linear part, then the (3,) offset."""
    return np.concatenate([np.asarray(aff[0], np.float64).reshape(9), np.asarray(aff[1], np.float64)])


def _trs_scalar(fields: tuple[np.ndarray, np.ndarray, np.ndarray], center: np.ndarray,
                scale_orientation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`mpeg4fa.model._geometry.trs_affine` for one frame in plain floats: (3, 3) linear part and (3,)
    offset of T·C·R·SR·S·SR⁻¹·C⁻¹ (D4, D9)."""
    (tx, ty, tz), (qx, qy, qz, qw), (sx, sy, sz) = (tuple(map(float, f)) for f in fields)
    r = _quat_matrix(qx, qy, qz, qw)
    ax, ay, az, ang = (float(v) for v in scale_orientation)
    if ang == 0.0 or (sx == sy == sz):
        lin = [[r[i][j] * (sx, sy, sz)[j] for j in range(3)] for i in range(3)]
    else:
        n = math.sqrt(ax * ax + ay * ay + az * az) or 1.0
        h = 0.5 * ang
        sh = math.sin(h) / n
        sr = _quat_matrix(ax * sh, ay * sh, az * sh, math.cos(h))
        s = (sx, sy, sz)
        m = [[sum(sr[i][k] * s[k] * sr[j][k] for k in range(3)) for j in range(3)] for i in range(3)]
        lin = [[sum(r[i][k] * m[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    cx, cy, cz = (float(v) for v in center)
    off = [(tx, ty, tz)[i] + (cx, cy, cz)[i] - (lin[i][0] * cx + lin[i][1] * cy + lin[i][2] * cz) for i in range(3)]
    return np.array(lin), np.array(off)


def _quat_matrix(x: float, y: float, z: float, w: float) -> list[list[float]]:
    """The rotation matrix of the xyzw quaternion (normalised here)."""
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def _scalar_fields(neutral: tuple[tuple[float, ...], ...], ops, row: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """D4 for one frame in plain floats (the batch path's quaternion arithmetic, without array overhead) from a
    Transform's neutral (rotation quaternion xyzw, scale, translation): translation (3,), rotation quaternion
    (4,) xyzw, scale (3,); None when no op has a non-zero amplitude."""
    (qx, qy, qz, qw), (sx, sy, sz), (tx, ty, tz) = neutral
    moved = False
    for op, unit in ops:
        a = float(row[op.channel]) * unit
        if a == 0.0:
            continue
        moved = True
        if op.kind == "rotation":
            h = 0.5 * a * op.angle
            sh = math.sin(h)
            bx, by, bz, bw = op.axis[0] * sh, op.axis[1] * sh, op.axis[2] * sh, math.cos(h)
            qx, qy, qz, qw = (qw * bx + qx * bw + qy * bz - qz * by, qw * by - qx * bz + qy * bw + qz * bx,
                              qw * bz + qx * by - qy * bx + qz * bw, qw * bw - qx * bx - qy * by - qz * bz)
        elif op.kind == "translation":
            tx, ty, tz = tx + a * op.vec[0], ty + a * op.vec[1], tz + a * op.vec[2]
        else:
            sx *= 1.0 + a * (op.vec[0] - 1.0)
            sy *= 1.0 + a * (op.vec[1] - 1.0)
            sz *= 1.0 + a * (op.vec[2] - 1.0)
    if not moved:
        return None
    return np.array([tx, ty, tz]), np.array([qx, qy, qz, qw]), np.array([sx, sy, sz])


class _DeformCoord:
    """Single-frame fast path (``deform``): few active FaceDefMesh entries → per-entry fancy adds (O(their
    rows)); many → one sparse matrix–vector product over the tables' non-zeros (scipy CSR, float32)."""

    def __init__(self, cp: Any, ct: _tab.CoordTargets) -> None:
        self.n_t = cp.n_t
        if not cp.n_t:
            return
        entries, first = np.unique(ct.entry, return_index=True)
        entries = entries[np.argsort(first)]
        n_int = np.array([int(np.count_nonzero(ct.entry == e)) for e in entries])
        mi = int(n_int.max())
        tgt = np.full((entries.shape[0], mi), cp.n_t, np.int64)   # cp.n_t → the appended zero weight
        v_rows, d_rows = [], []
        for ei, e in enumerate(entries.tolist()):
            js = np.nonzero(ct.entry == e)[0]
            tgt[ei, : js.shape[0]] = js
            idx = cp.target_indices[js[0]]
            d = np.zeros((idx.shape[0], mi, 3))
            for r, j in enumerate(js.tolist()):
                d[:, r] = ct.disp[j]
            v_rows.append(idx)
            d_rows.append(d)
        self.tgt = tgt
        self.n_rows = int(sum(i.shape[0] for i in v_rows))
        self.nnz = int(sum(i.shape[0] * int(k) * 3 for i, k in zip(v_rows, n_int)))
        # per-entry layout for frames where only a few entries move: vertex indices (unique within an entry,
        # D2) and D as (n_intervals, K, 3) float32
        self.entry_idx = v_rows
        self.entry_d = [np.ascontiguousarray(d.transpose(1, 0, 2), dtype=np.float32) for d in d_rows]
        self.entry_rows = np.array([i.shape[0] for i in v_rows])
        self.n = cp.neutral.shape[0]
        self._csr = None
        self._csr_parts = (v_rows, d_rows, tgt)

    def csr(self):
        """(3N, n_t + 1) float32 CSR matrix M with M[3v + c, j] = D of target j at vertex v, coordinate c:
        many active entries → local += (M @ w).reshape(N, 3), one C loop over the non-zeros (scipy)."""
        if self._csr is None:
            from scipy import sparse

            v_rows, d_rows, tgt = self._csr_parts
            rows, cols, vals = [], [], []
            for ei, (idx, d) in enumerate(zip(v_rows, d_rows)):
                for i in range(d.shape[1]):
                    j = int(tgt[ei, i])
                    if j == self.n_t:
                        continue
                    for c in range(3):
                        rows.append(3 * idx + c)
                        cols.append(np.full(idx.shape[0], j, np.int64))
                        vals.append(d[:, i, c])
            m = sparse.csr_matrix((np.concatenate(vals).astype(np.float32),
                                   (np.concatenate(rows), np.concatenate(cols))), shape=(3 * self.n, self.n_t + 1))
            m.sum_duplicates()
            m.indices = m.indices.astype(np.int32)
            m.indptr = m.indptr.astype(np.int32)
            self._csr = m
        return self._csr

    def add_to(self, local: np.ndarray, w: np.ndarray) -> None:
        """local (N, 3) float32 += Σ weights × D for one frame; w (n_t,) scaled weights s_f·ℓ."""
        if not self.n_t:
            return
        we = np.append(w, 0.0).astype(np.float32)[self.tgt]          # (E, max_intervals)
        active = we.any(axis=1)
        if not active.any():
            return
        act = np.flatnonzero(active)
        # cost model (measured on a 2-core machine): ~12 µs per entry + ~15 ns per row, vs ~1 ns per non-zero
        if 12e-6 * act.shape[0] + 15e-9 * float(self.entry_rows[act].sum()) < 1e-9 * self.nnz:
            for ei in act.tolist():
                wi = we[ei]
                d = self.entry_d[ei]
                nzi = np.flatnonzero(wi).tolist()
                contrib = d[nzi[0]] * wi[nzi[0]]
                for i in nzi[1:]:
                    contrib += d[i] * wi[i]
                local[self.entry_idx[ei]] += contrib
            return
        wfull = np.append(w, 0.0).astype(np.float32)
        local += (self.csr() @ wfull).reshape(-1, 3)
