"""The numpy (GEMM) batch backend of the decoder: a Coordinate's displacement basis cut into column blocks that
follow the tables' sparsity, and the fill ``[W 1] @ [B; neutral]`` block by block.  Used by the plans
(:mod:`mpeg4fa.animate.plan`) and timed against the compiled kernel by :mod:`mpeg4fa.animate.calibrate`;
``cp`` is a Coordinate plan (``target_indices``, ``target_disp``, ``n_t``)."""

from __future__ import annotations

from typing import Any

import numpy as np

BIN = 32               # vertex granularity of the column segmentation
MAX_SEGMENT = 4096     # longest column segment (vertices)
SEGMENT_OVERHEAD = 1e5    # cost of one extra GEMM call, in flops per frame (call overhead, small-GEMM loss)
SUB_CHUNK = 2048       # frames per GEMM call


def _segments(indices: list[np.ndarray], n: int) -> np.ndarray:
    """Split the vertex range 0..n into contiguous column segments (borders on multiples of BIN) minimising
    Σ_segments (6 · |targets touching it| · width + SEGMENT_OVERHEAD): a dynamic programme over bins, so each
    GEMM uses only the targets that move some vertex of its segment."""
    nb = (n + BIN - 1) // BIN
    if not indices or nb <= 1:
        return np.array([0, n], np.int64)
    touch = np.zeros((len(indices), nb), bool)
    for j, idx in enumerate(indices):
        touch[j, idx // BIN] = True
    max_len = max(1, MAX_SEGMENT // BIN)
    best = np.full(nb + 1, np.inf)
    best[0] = 0.0
    back = np.zeros(nb + 1, np.int64)
    width = np.minimum(np.arange(1, nb + 1) * BIN, n)
    for a in range(nb):
        stop = min(nb, a + max_len)
        cum = np.logical_or.accumulate(touch[:, a:stop], axis=1).sum(axis=0)      # |T[a, b)| for b = a+1..
        w = width[a:stop] - a * BIN
        cost = best[a] + 6.0 * cum * w + SEGMENT_OVERHEAD
        ends = np.arange(a + 1, stop + 1)
        better = cost < best[ends]
        best[ends[better]] = cost[better]
        back[ends[better]] = a
    cuts = [nb]
    while cuts[-1] > 0:
        cuts.append(int(back[cuts[-1]]))
    return np.minimum(np.array(cuts[::-1], np.int64) * BIN, n)


def blocks_of(cp: Any, lin: np.ndarray, neutral: np.ndarray) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
    """Column blocks of a Coordinate's basis: per segment of ``_segments``, the targets that move any of them (plus
    the index n_t of the ones column) and the dense (n_tb + 1, 3·width) float32 block of raw D (rotated by
    ``lin``) whose last row is the neutral (Face-frame, or local if the chain is animated) points.

    Only the targets touching a block take part in its GEMM, so the work follows the tables' sparsity when
    vertex order has spatial locality (as meshes usually do); a block no target touches is a copy."""
    n = neutral.shape[0]
    ct_idx = cp.target_indices
    bounds = _segments(ct_idx, n)
    seg_of = np.searchsorted(bounds, np.arange(0, n, BIN), side="right") - 1   # bin → segment
    touched: list[set[int]] = [set() for _ in range(len(bounds) - 1)]
    for j, idx in enumerate(ct_idx):
        for b in np.unique(seg_of[idx // BIN]).tolist():
            touched[b].add(j)
    out = []
    flat_neutral = neutral.reshape(-1)
    for b, tset in enumerate(touched):
        a, e = int(bounds[b]), int(bounds[b + 1])
        tj = np.array(sorted(tset) + [cp.n_t], np.int64)          # cp.n_t: the column of ones (neutral row)
        dense = np.zeros((tj.shape[0] - 1, e - a, 3), np.float64)
        for r, j in enumerate(tj[:-1].tolist()):
            idx = ct_idx[j]
            sel = (idx >= a) & (idx < e)
            dense[r, idx[sel] - a] = cp.target_disp[j][sel]
        dense = (dense @ lin.T).reshape(tj.shape[0] - 1, 3 * (e - a))
        dense = np.vstack([dense, flat_neutral[None, 3 * a:3 * e]]).astype(np.float32)
        out.append((3 * a, 3 * e, tj, dense))
    return out


def fill_points(flat: np.ndarray, w32: np.ndarray, blocks) -> None:
    """flat (T, 3N) float32 output ← [W 1] @ [B; neutral] for weights w32 (T, n_t) float32, block by block
    (:func:`blocks_of`), SUB_CHUNK frames at a time (the numpy backend).

    The neutral points are the last row of each block (weight column of ones), so each output element is
    written once, by the GEMM itself."""
    t = flat.shape[0]
    w_ext = np.empty((min(t, SUB_CHUNK), w32.shape[1] + 1), np.float32)
    for s0 in range(0, t, SUB_CHUNK):
        s1 = min(t, s0 + SUB_CHUNK)
        w = w_ext[: s1 - s0]
        w[:, :-1] = w32[s0:s1]
        w[:, -1] = 1.0
        for a, e, tj, dense in blocks:
            view = flat[s0:s1, a:e]
            if tj.shape[0] == 1:
                view[...] = dense[0]
            else:
                np.matmul(w[:, tj], dense, out=view)
