"""FAPs <-> rig weights, both ways by bounded least squares on the mapping M (S, 68) (issue 24).

Shapes: T frames, S shapes, n = the FAPs the rig covers.  FAP columns are compared in *shape-relative*
units: FAP j is divided by c_j (C = diag(1/c)) = max_s |M[s, j]| (its largest weight-1 value), so a jaw drop in MNS, an
eyelid in IRISD and an eyeball angle in AU count alike and nothing depends on a model (values in FAPU).

* FAPs -> weights: ``w = argmin_{0 <= w <= 1} |R^T w - f / c|^2 + lam |w|^2`` (:func:`faps_to_weights`).
* weights -> FAPs: the FAP vector whose analysis gives back w, within the FAPs' documented ranges (D10):
  ``g = argmin_{lb <= g <= ub} |R (g - R^T w)|^2 + mu |g|^2`` with R = M C, g = f / c (:func:`weights_to_faps`).
  Without active bounds its solution is ``f = M^T w`` (the C-metric minimum-norm vector with that
  projection); when a combination leaves a FAP's range (a blink plus a squint closing the lid past
  1080 IRISD) the solve moves what it can onto the rig's other FAPs instead of clipping.
"""

from __future__ import annotations

import numpy as np

from .. import spec
from ..fap.stream import FapStream
from .mapping import Rig

#: ridge weights (relative to the shape-space terms): pick the minimum-norm answer among equals
LAM_WEIGHTS = 1e-4
MU_FAPS = 1e-6
#: weight of the "weights sum to 1" row for mixtures (visemes), in shape-relative units
SIMPLEX_WEIGHT = 10.0


def _scales(rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    cols = np.flatnonzero(rig.covered)
    c = np.abs(rig.matrix[:, cols]).max(axis=0)
    return cols, c


def _unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u, inv = np.unique(np.round(a, 9), axis=0, return_inverse=True)
    return u, inv.reshape(-1)


def effective_faps(stream: FapStream, *, highlevel: bool = True) -> np.ndarray:
    """(T, 68) float64 low-level FAP values per frame as the decoder sees them: untransmitted values held
    (D6 "hold"), and with ``highlevel`` FAP 1/2 visemes and expressions added as their low-level
    definitions (facedefs/highlevel.toml) at amplitude/63 (D5)."""
    from ..animate.values import fill, fill_categorical

    low = fill(stream.mask, stream.values, stream.frame_numbers, "hold")
    low[:, :2] = 0.0
    if highlevel and (stream.mask[:, 0].any() or stream.mask[:, 1].any()):
        vis, expr = _highlevel_tables()
        v = fill_categorical(stream.mask[:, 0], stream.viseme, "hold")
        e = fill_categorical(stream.mask[:, 1], stream.expression, "hold")
        seen = stream.mask[:, 0].cumsum() > 0
        for t in np.flatnonzero(seen):
            b = float(v[t, 2])
            for sel, amp in ((int(v[t, 0]), b), (int(v[t, 1]), 63.0 - b)):
                if sel in vis:
                    low[t] += vis[sel] * amp / 63.0
        seen = stream.mask[:, 1].cumsum() > 0
        for t in np.flatnonzero(seen):
            for sel, amp in ((int(e[t, 0]), float(e[t, 1])), (int(e[t, 2]), float(e[t, 3]))):
                if sel in expr:
                    low[t] += expr[sel] * amp / 63.0
    return low


def _highlevel_tables() -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
    import tomllib

    from .._data import data_dir

    data = tomllib.loads(data_dir("facedefs").joinpath("highlevel.toml").read_text(encoding="utf-8"))
    out = []
    for kind in ("viseme", "expression"):
        d = {}
        for k, row in data.get(kind, {}).items():
            v = np.zeros(68)
            for f, val in row.get("faps", {}).items():
                v[int(f) - 1] = float(val)
            d[int(k)] = v
        out.append(d)
    return out[0], out[1]


def faps_to_weights(rig: Rig, faps: np.ndarray, shapes: np.ndarray | None = None, *,
                    simplex: bool = False) -> np.ndarray:
    """Weights (T, S) in [0, 1] that best reproduce ``faps`` (T, 68) (bounded least squares, see the module
    docs).  ``shapes``: (S,) bool, the shapes that take part (others stay 0; default: every shape with a
    non-empty row).  ``simplex``: the weights are a mixture (visemes): shapes with an empty row (sil) take
    part too and the weights are held to sum to 1 (a row ``SIMPLEX_WEIGHT · (Σw − 1)`` in the least squares),
    so that one open vowel is not explained as a closed mouth plus two others."""
    from scipy.optimize import lsq_linear, nnls

    faps = np.asarray(faps, np.float64)
    cols, c = _scales(rig)
    nonempty = np.any(rig.matrix != 0, axis=1) | simplex
    use = nonempty if shapes is None else np.asarray(shapes, bool) & nonempty
    out = np.zeros((faps.shape[0], len(rig.shapes)))
    if not use.any() or faps.shape[0] == 0:
        return out
    a = (rig.matrix[use][:, cols] / c).T                    # (n, S') shape-relative FAP columns
    k = a.shape[1]
    ridge = np.sqrt(LAM_WEIGHTS) * np.diag(np.any(a != 0, axis=0).astype(float))   # not on sil (empty row)
    blocks = [a, ridge] + ([SIMPLEX_WEIGHT * np.ones((1, k))] if simplex else [])
    a_full = np.vstack(blocks)
    tail = np.zeros(k + simplex)
    if simplex:
        tail[-1] = SIMPLEX_WEIGHT
    target = faps[:, cols] / c
    u, inv = _unique_rows(target)
    sol = np.zeros((len(u), a.shape[1]))
    pinv = np.linalg.pinv(a_full)
    for i, row in enumerate(u):
        b = np.concatenate([row, tail])
        x = pinv @ b
        if x.min() < 0 or x.max() > 1:
            x = nnls(a_full, b)[0]                     # the lower bound alone (fast); both when needed
            if x.max() > 1:
                x = lsq_linear(a_full, b, bounds=(0.0, 1.0), method="bvls").x
        sol[i] = np.clip(x, 0.0, 1.0)
    out[:, use] = sol[inv]
    return out


def _fap_bounds(cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.empty(len(cols)), np.empty(len(cols))
    for k, j in enumerate(cols.tolist()):
        lo[k], hi[k] = spec.fap(j + 1).documented_range
    return lo, hi


def weights_to_faps(rig: Rig, weights: np.ndarray) -> np.ndarray:
    """FAP values (T, 68) float64 for rig weights (T, S) (bounded least squares, see the module docs).
    FAPs the rig does not cover are 0."""
    from scipy.optimize import lsq_linear

    w = np.asarray(weights, np.float64)
    cols, c = _scales(rig)
    out = np.zeros((w.shape[0], 68))
    if len(cols) == 0 or w.shape[0] == 0:
        return out
    mc = rig.matrix[:, cols] / c                            # R = M C (S, n): shape rows in shape-relative units
    p = mc
    lo, hi = _fap_bounds(cols)
    lo_g, hi_g = lo / c, hi / c
    a_full = np.vstack([p, np.sqrt(MU_FAPS) * np.eye(len(cols))])
    u, inv = _unique_rows(w)
    sol = np.zeros((len(u), len(cols)))
    for i, row in enumerate(u):
        g0 = row @ mc                                        # R^T w
        if np.all(g0 >= lo_g) and np.all(g0 <= hi_g):
            sol[i] = g0                                      # no bound active: the solution (module docs)
            continue
        b = np.concatenate([p @ g0, np.zeros(len(cols))])
        sol[i] = lsq_linear(a_full, b, bounds=(lo_g, hi_g), method="bvls").x
    out[:, cols] = sol[inv] * c
    return out


def angles_from_faps(rig: Rig, faps: np.ndarray) -> np.ndarray:
    """(T, len(rig.angles)) radians from the angle FAPs (0 for angles without a FAP)."""
    out = np.zeros((faps.shape[0], len(rig.angles)))
    for k, a in enumerate(rig.angles):
        if a.fap and a.scale:
            out[:, k] = faps[:, a.fap - 1] / a.scale
    return out


def faps_from_angles(rig: Rig, angles: np.ndarray, faps: np.ndarray, present: np.ndarray) -> None:
    """Write angle FAPs (scale × radians) into ``faps`` (T, 68) for the angle columns ``present`` (A,) bool."""
    for k, a in enumerate(rig.angles):
        if a.fap and a.scale and present[k]:
            faps[:, a.fap - 1] = angles[:, k] * a.scale


def visemes_from_stream(rig: Rig, stream: FapStream, faps: np.ndarray | None = None) -> np.ndarray:
    """Oculus viseme weights (T, 15): from FAP 1 where it was transmitted (D5: v1 gets b/63, v2 (63−b)/63;
    select 0 = sil), else solved from the low-level lip FAPs as a mixture (weights summing to 1, sil the
    neutral face); sil takes what the others leave."""
    from ..animate.values import fill_categorical

    t = stream.n_frames
    low = effective_faps(stream, highlevel=False) if faps is None else faps
    w = faps_to_weights(rig, low, simplex=True)
    if stream.mask[:, 0].any():
        v = fill_categorical(stream.mask[:, 0], stream.viseme, "hold")
        seen = np.flatnonzero(stream.mask[:, 0].cumsum() > 0)
        for k in seen.tolist():
            row = np.zeros(len(rig.shapes))
            b = float(np.clip(v[k, 2], 0, 63))
            for sel, amp in ((int(v[k, 0]), b / 63.0), (int(v[k, 1]), 1.0 - b / 63.0)):
                if 0 <= sel < len(row):
                    row[sel] += amp
            w[k] = row
    w[:, 0] = 0.0
    w[:, 0] = np.clip(1.0 - w.sum(axis=1), 0.0, 1.0)
    return w[:t]


def stream_from_faps(faps: np.ndarray, times: np.ndarray, fps: float, name: str, *,
                     covered: np.ndarray | None = None, source: str = "<retarget>") -> FapStream:
    """A FapStream of ``faps`` (T, 68) at ``times`` (T,) seconds resampled to frames of ``fps`` (linear
    interpolation at frame times; frames from round(t0·fps) to round(t_end·fps)).  ``covered`` (68,) bool:
    the FAPs transmitted (mask); values rounded to integers (the usual .fap form)."""
    times = np.asarray(times, np.float64)
    faps = np.asarray(faps, np.float64)
    if covered is None:
        covered = np.any(faps != 0, axis=0)
    covered = covered.copy()
    covered[:2] = False
    if len(times) == 0:
        return FapStream.empty(0, fps=fps, name=name, source=source)
    f0, f1 = int(round(times[0] * fps)), int(round(times[-1] * fps))
    frames = np.arange(f0, f1 + 1, dtype=np.int64)
    ft = frames / fps
    st = FapStream.empty(len(frames), fps=fps, name=name, source=source)
    st.frame_numbers = frames
    for j in np.flatnonzero(covered).tolist():
        col = np.interp(ft, times, faps[:, j]) if len(times) > 1 else np.full(len(frames), faps[0, j])
        st.values[:, j] = np.round(col).astype(np.float32)
        st.mask[:, j] = True
    return st
