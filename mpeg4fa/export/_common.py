"""Helpers shared by the writers: input checks, VRML Transform matrices, the exact FaceDefTables form
evaluated in numpy, names, frame file names, progress and audio.

Conventions (see ``mpeg4fa.animate.animation``): T frames, N points, quaternions (x, y, z, w), matrices act on
column vectors, a Transform's local matrix is the VRML97 product T·C·R·SR·S·SR⁻¹·C⁻¹ (D4, D9).
"""

from __future__ import annotations

import re
import wave
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ..errors import ExportError, ValidationError

T = TypeVar("T")

#: ``progress(items, total, description) -> iterable`` (the signature of ``mpeg4fa.cli._common.progress``).
Progress = Callable[[Iterable[Any], int, str], Iterable[Any]]


def iterate(items: Iterable[T], total: int, description: str, progress: Progress | None) -> Iterator[T]:
    """``items`` wrapped in the caller's progress bar (or as is)."""
    if progress is None:
        yield from items
    else:
        yield from progress(items, total, description)


# --------------------------------------------------------------------------------------------- checks

def without_missing_exact(anim: Any) -> Any:
    """``anim`` itself, or (decoded with ``exact=False``: meshes name coords but ``coords`` is empty) a shallow
    copy whose meshes have ``coord = -1``, so writers fall back to the baked points."""
    import copy
    import dataclasses

    if anim.coords or all(m.coord < 0 for m in anim.meshes):
        return anim
    out = copy.copy(anim)
    out.meshes = [dataclasses.replace(m, coord=-1) for m in anim.meshes]
    return out


def check_animation(anim: Any, points: bool | Iterable[int] = True) -> None:
    """Refuse an Animation whose arrays disagree in shape or hold non-finite numbers (nothing is written).

    ``points``: which meshes' baked points the writer uses and must be finite (True = all, False = none;
    writers of the exact form only need the coords and transforms).  Raises :class:`ValidationError` naming
    the mesh/transform/coord and the first bad index.
    """
    check_points = set(range(len(anim.meshes))) if points is True else set(points or ())
    t = int(np.asarray(anim.frame_numbers).shape[0])
    if t == 0:
        raise ValidationError("animation has no frames to export")
    times = np.asarray(anim.times, dtype=np.float64)
    if times.shape != (t,):
        raise ValidationError(f"animation: times has shape {times.shape}, expected ({t},) like frame_numbers")
    if not np.all(np.isfinite(times)):
        raise ValidationError("animation: times holds a non-finite value")
    if t > 1 and not np.all(np.diff(times) > 0):
        i = int(np.argmax(~(np.diff(times) > 0))) + 1
        raise ValidationError(f"animation: times must increase strictly (frame {i}: {times[i]} after {times[i - 1]})")
    if not (np.isfinite(anim.fps) and anim.fps > 0):
        raise ValidationError(f"animation: fps = {anim.fps} is not a positive finite number")
    if not anim.meshes:
        raise ValidationError("animation has no meshes to export")
    for m, mesh in enumerate(anim.meshes):
        pts = np.asarray(mesh.points)
        if pts.ndim != 3 or pts.shape[0] != t or pts.shape[2] != 3:
            raise ValidationError(f"mesh {m} {mesh.name!r}: points has shape {pts.shape}, expected ({t}, N, 3)")
        if m in check_points:
            _finite(pts, f"mesh {m} {mesh.name!r}: points")
        faces = np.asarray(mesh.faces)
        if faces.size and (faces.ndim != 2 or faces.shape[1] != 3):
            raise ValidationError(f"mesh {m} {mesh.name!r}: faces has shape {faces.shape}, expected (F, 3)")
        if faces.size and (faces.min() < 0 or faces.max() >= pts.shape[1]):
            raise ValidationError(f"mesh {m} {mesh.name!r}: a face index is outside 0..{pts.shape[1] - 1}")
        if not -1 <= mesh.coord < len(anim.coords):
            raise ValidationError(f"mesh {m} {mesh.name!r}: coord {mesh.coord} is not an index of coords")
        if not -1 <= mesh.transform < len(anim.transforms):
            raise ValidationError(f"mesh {m} {mesh.name!r}: transform {mesh.transform} is not an index of transforms")
        if mesh.coord >= 0 and anim.coords[mesh.coord].neutral.shape[0] != pts.shape[1]:
            raise ValidationError(f"mesh {m} {mesh.name!r}: {pts.shape[1]} points but its coord "
                                  f"{mesh.coord} has {anim.coords[mesh.coord].neutral.shape[0]}")
    for c, coord in enumerate(anim.coords):
        _finite(np.asarray(coord.neutral), f"coord {c}: neutral")
        if coord.targets:
            w = coord.weights
            if w is None or np.shape(w) != (t, len(coord.targets)):
                raise ValidationError(f"coord {c}: weights has shape {None if w is None else np.shape(w)}, "
                                      f"expected ({t}, {len(coord.targets)})")
            _finite(np.asarray(w), f"coord {c}: weights")
        deltas = [np.asarray(tg.deltas) for tg in coord.targets]
        if deltas and not np.isfinite(np.concatenate([d.reshape(-1) for d in deltas])).all():
            for tg, d in zip(coord.targets, deltas):     # (one pass over all; per target only to name the bad one)
                _finite(d, f"coord {c} target {tg.name!r}: deltas")
    for i, tr in enumerate(anim.transforms):
        if not -1 <= tr.parent < i:
            raise ValidationError(f"transform {i} {tr.name!r}: parent {tr.parent} must come before it (or be -1)")
        for fld in ("translation", "rotation", "scale", "center", "scale_orientation"):
            _finite(np.asarray(getattr(tr, fld)), f"transform {i} {tr.name!r}: {fld}")


def _finite(a: np.ndarray, what: str) -> None:
    if a.size and not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValidationError(f"{what} holds a non-finite value at index {tuple(int(i) for i in bad)}")


# --------------------------------------------------------------------------------------------- rotations

def axis_angle_to_quat(aa: np.ndarray) -> np.ndarray:
    """(…, 4) axis-angle (x, y, z, angle rad) → (…, 4) unit quaternion (x, y, z, w); a zero axis → identity."""
    aa = np.asarray(aa, dtype=np.float64)
    axis = aa[..., :3]
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    unit = np.divide(axis, n, out=np.zeros_like(axis), where=n > 0)
    half = 0.5 * aa[..., 3:4] * (n > 0)
    return np.concatenate([unit * np.sin(half), np.cos(half)], axis=-1)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a·b of (…, 4) quaternions (x, y, z, w): rotation by b, then by a."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, np.float64), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, np.float64), -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, np.float64)
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def quat_normalize(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValidationError("a rotation quaternion is zero")
    return q / n


def quat_continuous(q: np.ndarray) -> np.ndarray:
    """(T, 4) quaternions with signs chosen so that neighbours lie in one hemisphere (slerp takes the short
    way); the same rotations."""
    q = np.array(q, np.float64)
    if len(q) > 1:
        step = np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0)
        q[1:] *= np.cumprod(step)[:, None]
    return q


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(…, 4) quaternion (x, y, z, w) → (…, 3, 3) rotation matrix (normalised first)."""
    x, y, z, w = np.moveaxis(quat_normalize(q), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


# --------------------------------------------------------------------------------------------- transforms

def local_matrices(tr: Any) -> np.ndarray:
    """(T, 4, 4) float64 VRML97 local matrix T·C·R·SR·S·SR⁻¹·C⁻¹ of a TransformTrack (D4, D9)."""
    t = np.asarray(tr.translation, np.float64)
    n = t.shape[0]
    c = np.asarray(tr.center, np.float64).reshape(3)
    r = quat_to_matrix(np.asarray(tr.rotation, np.float64))
    sr = quat_to_matrix(axis_angle_to_quat(np.asarray(tr.scale_orientation, np.float64).reshape(4)))
    s = np.asarray(tr.scale, np.float64)
    lin = r @ sr @ (s[:, :, None] * sr.T[None])                 # R·SR·S·SR⁻¹, (T, 3, 3)
    m = np.zeros((n, 4, 4))
    m[:, :3, :3] = lin
    m[:, :3, 3] = t + c - lin @ c                               # T·C·(lin)·C⁻¹
    m[:, 3, 3] = 1.0
    return m


def world_matrices(anim: Any, index: int, cache: dict[int, np.ndarray] | None = None) -> np.ndarray:
    """(T, 4, 4) Face-frame matrix of transform ``index`` (product up its parent chain); identity for -1."""
    if cache is not None and index in cache:
        return cache[index]
    if index < 0:
        m = np.broadcast_to(np.eye(4), (anim.n_frames, 4, 4))
    else:
        tr = anim.transforms[index]
        m = local_matrices(tr)
        if tr.parent >= 0:
            m = world_matrices(anim, tr.parent, cache) @ m
    if cache is not None:
        cache[index] = m
    return m


def apply(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(T, 4, 4) matrices applied to (T, N, 3) points → (T, N, 3) float64."""
    return np.einsum("tij,tnj->tni", m[:, :3, :3], pts) + m[:, None, :3, 3]


# --------------------------------------------------------------------------------------------- exact form

def coord_basis(coord: Any) -> Any:
    """A DeformedCoord's targets as one sparse (N·3, n_targets) float32 matrix (scipy CSR): column j holds
    target j's deltas at its listed vertices."""
    from scipy import sparse

    n = np.asarray(coord.neutral).shape[0]
    rows, cols, vals = [], [], []
    for j, tg in enumerate(coord.targets):
        idx = np.asarray(tg.indices, np.int64)
        rows.append((3 * idx[:, None] + np.arange(3)).ravel())
        cols.append(np.full(3 * idx.shape[0], j, np.int64))
        vals.append(np.asarray(tg.deltas, np.float32).ravel())
    if not rows:
        return sparse.csr_matrix((3 * n, 0), dtype=np.float32)
    return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(3 * n, len(coord.targets)), dtype=np.float32)


def evaluate_coord(coord: Any, frames: slice | np.ndarray | None = None, basis: Any = None,
                   dtype: Any = np.float64) -> np.ndarray:
    """(T, N, 3) ``dtype`` local points of a DeformedCoord: neutral + Σ_j weights[t, j]·deltas_j (D3).

    One sparse × dense product (``basis`` from :func:`coord_basis`, cached by the caller when evaluating in
    chunks); cost ∝ T × the number of listed (vertex, target) pairs."""
    neutral = np.asarray(coord.neutral, dtype)
    if not coord.targets:
        return neutral[None].copy()
    w = np.asarray(coord.weights)
    if frames is not None:
        w = w[frames]
    b = basis if basis is not None else coord_basis(coord)
    moved = np.asarray(b @ np.ascontiguousarray(w.T, dtype=np.float32))          # (3N, k)
    out = moved.T.reshape(w.shape[0], -1, 3).astype(dtype)
    out += neutral[None]
    return out


def extents(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame (k, 3) minimum and maximum of (k, N, 3) points (one long reduction per component)."""
    lo = np.stack([pts[..., c].min(axis=1) for c in range(3)], axis=1)
    hi = np.stack([pts[..., c].max(axis=1) for c in range(3)], axis=1)
    return lo, hi


def local_points(anim: Any, m: int, frames: slice | None = None, basis: Any = None,
                 dtype: Any = np.float64) -> np.ndarray:
    """(T, N, 3) float64 points of mesh instance ``m`` in its innermost Transform's frame (``frames``: a slice
    of the frames, default all).

    From the exact form when the mesh has a deformable coord, else the baked points mapped back through the
    inverse of the Transform chain (a singular chain matrix is an :class:`ExportError`).
    """
    mesh = anim.meshes[m]
    sl = frames if frames is not None else slice(None)
    n_t = len(range(*sl.indices(anim.n_frames)))
    if mesh.coord >= 0:
        pts = evaluate_coord(anim.coords[mesh.coord], sl, basis, dtype)
        if pts.shape[0] == 1 and n_t != 1:
            pts = np.repeat(pts, n_t, axis=0)
        return pts
    baked = np.asarray(mesh.points[sl], np.float64)
    if mesh.transform < 0:
        return baked
    w = world_matrices(anim, mesh.transform)[sl]
    det = np.linalg.det(w[:, :3, :3])
    if np.any(np.abs(det) < 1e-12):
        raise ExportError(f"mesh {mesh.name!r}: its Transform chain is singular at frame "
                          f"{int(np.argmax(np.abs(det) < 1e-12))}; export with bake=True")
    return apply(np.linalg.inv(w), baked)


def local_chunks(anim: Any, m: int, chunk: int = 256) -> Iterator[tuple[int, np.ndarray]]:
    """``(first frame, (k, N, 3) float32 local points)`` for mesh instance ``m`` in chunks of ``chunk`` frames."""
    mesh = anim.meshes[m]
    basis = coord_basis(anim.coords[mesh.coord]) if mesh.coord >= 0 else None
    for start in range(0, anim.n_frames, chunk):
        sl = slice(start, min(anim.n_frames, start + chunk))
        yield start, local_points(anim, m, sl, basis, np.float32).astype(np.float32, copy=False)


def local_is_static(anim: Any, m: int, rtol: float = 1e-6) -> bool:
    """True when mesh instance ``m``'s local points never change: no moving morph target, or (no deformable
    coord) the inverse-chain local points stay within ``rtol`` × (1 + max |point|) of frame 0's."""
    mesh = anim.meshes[m]
    if mesh.coord >= 0:
        coord = anim.coords[mesh.coord]
        return not coord.targets or not np.any(np.asarray(coord.weights)[1:] != np.asarray(coord.weights)[:1])
    first = None
    for _, pts in local_chunks(anim, m):
        first = pts[0] if first is None else first
        if np.max(np.abs(pts - first)) > rtol * (1.0 + float(np.abs(first).max(initial=0.0))):
            return False
    return True


#: the smallest σ of exact_targets: 1/σ stays finite for subnormal weights
_TINY = float(np.finfo(np.float64).tiny)


def exact_targets(coord: Any, dtype: Any = np.float64) -> tuple[list[str], list[np.ndarray], list[np.ndarray],
                                                                 np.ndarray]:
    """A DeformedCoord's targets in viewer form (glTF morph targets, UsdSkel blend shapes).

    Returns names, indices (K,), deltas (K, 3) float64 and weights (T, n') ``dtype`` in [0, 1] with
    Σ weights'·deltas' = Σ weights·deltas (D3): a target whose weight takes both signs is split into ``name``
    and ``name_neg`` (negated deltas), one that is never positive becomes ``name_neg``; deltas are multiplied
    and weights divided by σ = max(interval length, max |weight|) (1 when both are 0).  Non-negative weights
    suit Blender, which clamps negative shape-key values to 0 (KhronosGroup/glTF-Blender-IO#1364).
    """
    names: list[str] = []
    idx: list[np.ndarray] = []
    dls: list[np.ndarray] = []
    if not coord.targets:
        return names, idx, dls, np.zeros((np.shape(coord.weights)[0] if coord.weights is not None else 0, 0))
    w_all = np.asarray(coord.weights)                   # float32 weights stay float32 (no 8-byte copy)
    if not np.issubdtype(w_all.dtype, np.floating):
        w_all = w_all.astype(np.float64)
    pos_max = np.maximum(w_all.max(axis=0, initial=0.0).astype(np.float64), 0.0)
    neg_max = np.maximum(-w_all.min(axis=0, initial=0.0).astype(np.float64), 0.0)
    lo = np.array([float(t.lo) for t in coord.targets])
    hi = np.array([float(t.hi) for t in coord.targets])
    with np.errstate(invalid="ignore"):
        length = hi - lo
    length = np.where(np.isfinite(length) & (length > 0), length, 0.0)
    src: list[int] = []                                         # source column and factor per output target
    factor: list[float] = []
    for j, tg in enumerate(coord.targets):
        d = np.asarray(tg.deltas, np.float64)
        ind = np.asarray(tg.indices, np.int64)
        if pos_max[j] > 0 or neg_max[j] == 0:
            sigma = max(length[j], pos_max[j], _TINY) if pos_max[j] > 0 or length[j] > 0 else 1.0
            names.append(tg.name)
            idx.append(ind)
            dls.append(d * sigma)
            src.append(j)
            factor.append(1.0 / sigma)
        if neg_max[j] > 0:
            sigma = max(length[j], neg_max[j], _TINY)
            names.append(tg.name + "_neg")
            idx.append(ind)
            dls.append(d * -sigma)
            src.append(j)
            factor.append(-1.0 / sigma)
    weights = np.empty((w_all.shape[0], len(src)), dtype)       # one pass: scale, cast, clip
    fac = np.asarray(factor)
    if np.dtype(dtype) == np.float32:           # float32 output: gather and scale in float32 (half the bytes)
        w_all, fac = w_all.astype(np.float32, copy=False), fac.astype(np.float32)
    np.multiply(w_all if src == list(range(len(src))) else w_all[:, src], fac, out=weights, casting="unsafe")
    np.maximum(weights, 0.0, out=weights)                       # each part keeps its own sign
    return names, idx, dls, weights


def model_size(anim: Any) -> float:
    """Diagonal of the bounding box of all meshes over all frames (model units; 1.0 if degenerate)."""
    lo = np.min([np.asarray(m.points).reshape(-1, 3).min(0) for m in anim.meshes], axis=0)
    hi = np.max([np.asarray(m.points).reshape(-1, 3).max(0) for m in anim.meshes], axis=0)
    d = float(np.linalg.norm(hi - lo))
    return d if d > 0 else 1.0


# --------------------------------------------------------------------------------------------- names, files

_BAD = re.compile(r"[^A-Za-z0-9_.-]+")


_IDENT = re.compile(r"[^A-Za-z0-9_]+")


def unique_names(names: Iterable[str], fallback: str = "mesh", *, identifier: bool = False,
                 taken: Iterable[str] | None = None) -> list[str]:
    """Names made safe and unique (also against ``taken``): for file formats letters, digits and ``_.-`` not
    starting with a digit, ``.`` or ``-``; with ``identifier=True`` (USD prim names) letters, digits and ``_``
    not starting with a digit.  Empty names become ``<fallback><k>``."""
    bad = _IDENT if identifier else _BAD
    lead = "" if identifier else ".-"
    out: list[str] = []
    seen: set[str] = set(taken or ())
    for k, name in enumerate(names):
        base = bad.sub("_", name or "").strip("_") or f"{fallback}{k}"
        if base[0].isdigit() or base[0] in lead:
            base = f"_{base}"
        cand, i = base, 1
        while cand in seen:
            cand, i = f"{base}_{i}", i + 1
        seen.add(cand)
        out.append(cand)
    return out


def frame_file_names(frame_numbers: np.ndarray, suffix: str) -> list[str]:
    """``frame_00000<suffix>`` … by stream frame number (at least 5 digits, more if needed)."""
    fn = np.asarray(frame_numbers, np.int64)
    width = max(5, len(str(int(fn.max())))) if fn.size else 5
    return [f"frame_{int(f):0{width}d}{suffix}" for f in fn]


def mesh_color(mesh: Any) -> tuple[float, float, float]:
    """The mesh's diffuse colour (3 floats in 0..1), light grey when it has none."""
    if mesh.color is None:
        return (0.8, 0.8, 0.8)
    c = np.clip(np.asarray(mesh.color, np.float64).reshape(3), 0.0, 1.0)
    return (float(c[0]), float(c[1]), float(c[2]))


# --------------------------------------------------------------------------------------------- audio

@dataclass(frozen=True)
class AudioInfo:
    """A WAV file to play with the animation: path (absolute), rate (Hz), channels, duration (s)."""

    path: Path
    rate: int
    channels: int
    duration: float

    def as_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        uri = self.path.as_posix()
        if relative_to is not None:
            try:
                uri = self.path.relative_to(relative_to.resolve()).as_posix()
            except ValueError:
                pass
        return {"uri": uri, "mimeType": "audio/wav", "sampleRate": self.rate, "channels": self.channels,
                "duration": self.duration, "startTime": 0.0}


def read_audio(audio: str | Path | None) -> AudioInfo | None:
    """Check that ``audio`` is a readable PCM WAV file and return what the writers record about it."""
    if audio is None:
        return None
    p = Path(audio)
    try:
        with wave.open(str(p), "rb") as w:
            rate, ch, n = w.getframerate(), w.getnchannels(), w.getnframes()
    except FileNotFoundError:
        raise ExportError(f"{p}: audio file not found") from None
    except (wave.Error, EOFError, OSError) as exc:
        raise ExportError(f"{p}: not a PCM WAV file ({exc})") from None
    if rate <= 0:
        raise ExportError(f"{p}: WAV sample rate {rate} is not positive")
    return AudioInfo(p.resolve(), rate, ch, n / rate)
