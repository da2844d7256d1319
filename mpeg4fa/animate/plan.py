"""Compiled decode plans (batch GEMM and single-frame paths) for one model and one set of unit/beyond options.

Vectorisation (D3): every (table, FaceDefMesh entry, interval) is a morph target with weight
w[t, j] = s_f · ℓ_j(P_t), ℓ_j(P) = clip(P, lo_j, hi_j) − clip(0, lo_j, hi_j); lo_0 = −∞ / hi_{N−2} = +∞ under
``beyond="extrapolate"``, the finite borders under ``"clamp"`` (which equals clamping P into [I_0, I_{N−1}]).
Batch points = [W 1] @ [B; neutral] as float32 GEMMs over contiguous column segments chosen so that each GEMM
uses only the targets that touch it; static Transform chains are folded into B (D9).
"""

from __future__ import annotations

import threading
import weakref
from typing import Any, cast

import numpy as np

from .. import spec
from ..errors import Diagnostic, LimitError, ValidationError
from ..limits import FRAME_POINT_BYTES, default_limits
from ..model import tables as _tab
from ..model._geometry import axis_angle_to_quat, quat_mul, trs_affine
from ..model.facemodel import FaceModel
from . import buffers as _buffers
from . import gemm as _gemm
from ._finite import check_finite as _check_finite
from ._finite import deltas32 as _deltas32
from .animation import AnimatedMesh, Animation, DeformedCoord, MorphTarget, TransformTrack

_NO_CH = _tab.N_CHANNELS  # index of the all-zero amplitude column


def _unit_for(model: FaceModel, fap_id: int, use_fapu: bool, missing: dict[int, Any] | None = None) -> float:
    """s_f (D3) / FAPU_f (D4) of a table: 1 for FAP 1/2 or when model units are chosen, AU for angles.  If the
    needed length FAPU is unavailable (D1, D12) the FAP is recorded in ``missing`` (fap → the D1 error) and 0 is
    returned; the decoder raises that error before decoding (D1: the model needs that FAPU)."""
    if fap_id <= 2 or not use_fapu:
        return 1.0
    u = spec.fap(fap_id).units
    if u == "AU":
        return spec.AU
    name = u + "0"
    if name in model.fapu_errors:
        if missing is None:
            raise model.fapu_errors[name]
        missing[fap_id] = model.fapu_errors[name]
        return 0.0
    return model.fapu[name] / 1024.0


class _CoordPlan:
    """Per Coordinate: target borders, scales, channels, vertex indices and raw D per target."""

    def __init__(self, model: FaceModel, c: int, beyond: str, table_units: str, missing: dict[int, Any]) -> None:
        ct = model.targets[c]
        self.n_t = n_t = len(ct)
        neutral = model.coords[c].neutral
        self.neutral = neutral
        if n_t:
            ext = beyond == "extrapolate"
            self.lo = np.where(ct.first & ext, -np.inf, ct.lo)
            self.hi = np.where(ct.last & ext, np.inf, ct.hi)
            self.scale = np.array([_unit_for(model, int(f), table_units == "fapu", missing)
                                   for f in ct.fap_id])
            self.ch0 = ct.channels[:, 0].copy()
            self.ch1 = np.where(ct.channels[:, 1] >= 0, ct.channels[:, 1], _NO_CH)
            active = np.unique(np.concatenate(ct.indices)) if n_t else np.zeros(0, np.int64)
        else:
            self.lo = self.hi = self.scale = np.zeros(0)
            self.ch0 = self.ch1 = np.zeros(0, np.int64)
            active = np.zeros(0, np.int64)
        self.active = active
        self.target_disp = ct.disp  # per target (K, 3) raw D (model units per FAP unit before s_f)
        self.target_indices = [np.asarray(i, np.int64) for i in ct.indices]
        deltas = _deltas32(model, ct, self.scale)
        self.targets = [
            MorphTarget(name=ct.names[j], fap_id=int(ct.fap_id[j]), select=int(ct.select[j]),
                        interval=int(ct.interval[j]), lo=float(ct.lo[j]), hi=float(ct.hi[j]),
                        indices=np.asarray(ct.indices[j], np.int64), deltas=deltas[j])
            for j in range(n_t)]
        self._clip0 = np.clip(0.0, self.lo, self.hi) if n_t else np.zeros(0)
        self._two = np.nonzero(self.ch1 != _NO_CH)[0]    # targets driven by two channels (FAP 1/2, D5)

    def lengths(self, amp: np.ndarray) -> np.ndarray:
        """ℓ (T, n_t) float64 for channel amplitudes amp (T, N_CHANNELS + 1) (D3, D5)."""
        lo, hi, c0 = self.lo, self.hi, self._clip0
        out = np.clip(amp[:, self.ch0], lo, hi) - c0
        two = self._two
        if two.size:                                         # the other targets' second term is exactly 0
            out[:, two] += np.clip(amp[:, self.ch1[two]], lo[two], hi[two]) - c0[two]
        return out


class _Plan:
    """Everything that depends on the model and the decode options but not on the frames."""

    def __init__(self, model: FaceModel, beyond: str, table_units: str, transform_units: str) -> None:
        # weakly: the plan cache (:func:`plan_for`) is keyed weakly by the model, so a plan must not keep it alive
        self._model = weakref.ref(model)
        #: FAP → the D1 error for FAPs whose tables need an unavailable FAPU (raised when the FAP is used)
        self.missing: dict[int, Any] = {}
        self.coords = [_CoordPlan(model, c, beyond, table_units, self.missing) for c in range(len(model.coords))]
        # transform ops grouped by node, in composition order (already sorted, D4/D5/D13)
        self.node_ops: dict[int, list[tuple[_tab.TransformOp, float]]] = {}
        for op in model.ops:
            unit = _unit_for(model, op.fap_id, transform_units == "fapu", self.missing)
            self.node_ops.setdefault(id(op.node), []).append((op, unit))
        self.animated = [id(t.node) in self.node_ops for t in model.transforms]
        # per mesh instance: column blocks of the basis, with a static chain folded in (or local, if animated)
        self.inst: list[dict[str, Any]] = []
        for m in model.meshes:
            cp = self.coords[m.coord]
            animated = any(self.animated[k] for k in m.chain)
            if animated:
                lin, off = np.eye(3), np.zeros(3)
            else:
                lin, off = model.instance_affine(m)
            with np.errstate(over="ignore", invalid="ignore"):
                neutral = (cp.neutral @ lin.T + off).astype(np.float32)
            if not np.isfinite(neutral.sum(dtype=np.float64)):
                pos = m.node.where("coord")
                raise ValidationError(f"mesh {m.name}: its neutral points (after the static Transforms) are beyond "
                                      f"the float32 range of the decoded points (D10)",
                                      pos.source if pos else model.source, pos.line if pos else None,
                                      pos.col if pos else None)
            self.inst.append({"animated": animated, "neutral": neutral, "lin": lin})
        self._deform: Any = None             # the single-frame path (mpeg4fa.animate.single.FramePlan), lazily
        self._static_affine = [None if d["animated"] else model.instance_affine(m)
                               for m, d in zip(model.meshes, self.inst)]

    @property
    def model(self) -> FaceModel:
        m = self._model()
        if m is None:                                         # pragma: no cover - the plan outlived its model
            raise ReferenceError("the plan's FaceModel no longer exists")
        return m

    def deform(self, amp: np.ndarray) -> list[np.ndarray]:
        """One frame: amp (1, N_CHANNELS + 1) → per mesh instance (N, 3) float32 Face-frame points (quiet:
        points beyond the float32 range are a ValidationError, issue #29); :mod:`mpeg4fa.animate.single`."""
        if self._deform is None:
            from .single import FramePlan

            self._deform = FramePlan(self)
        return self._deform.deform(amp)

    # ---------------------------------------------------------------- transforms (D4)
    def transform_fields(self, amp: np.ndarray, frame_numbers: np.ndarray, diags: list[Diagnostic] | None,
                         only: set[int] | None = None) -> list[tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
        """Per Transform instance: translation (T, 3), rotation quaternion (T, 4) xyzw, scale (T, 3) after D4
        (``only``: node ids to compute; the others give None).  Ops with an all-zero amplitude are skipped."""
        t = amp.shape[0]
        by_node: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        out: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = []
        for k, tr in enumerate(self.model.transforms):
            key = id(tr.node)
            if only is not None and key not in only:
                out.append(None)
                continue
            if key not in by_node:
                q = np.broadcast_to(tr.rotation_quat, (t, 4)).copy()
                s = np.broadcast_to(tr.scale, (t, 3)).copy()
                tt = np.broadcast_to(tr.translation, (t, 3)).copy()
                for op, unit in self.node_ops.get(key, []):
                    a = amp[:, op.channel] * unit
                    if not a.any():
                        continue
                    if op.kind == "rotation":
                        q = quat_mul(q, axis_angle_to_quat(op.axis, a * op.angle))
                    elif op.kind == "translation":
                        tt += a[:, None] * op.vec
                    else:
                        s *= 1.0 + a[:, None] * (op.vec - 1.0)
                        if diags is not None:
                            bad = np.nonzero(np.any(s <= 0, axis=1))[0]
                            if bad.size:
                                diags.append(Diagnostic(
                                    f"FAP {op.fap_id} ({spec.FAP_NAMES[op.fap_id]}) makes a scale component of "
                                    f"Transform {tr.name} \u2264 0 in frame {int(frame_numbers[bad[0]])} "
                                    f"({bad.size} frames); used as computed (D4)", self.model.source,
                                    code="D4"))
                by_node[key] = (tt, q, s)
            out.append(by_node[key])
        return out

    def blocks(self, mi: int) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        """The GEMM column blocks of mesh instance ``mi`` (numpy backend), built on first use."""
        d = self.inst[mi]
        if "blocks" not in d:
            d["blocks"] = _gemm.blocks_of(self.coords[self.model.meshes[mi].coord], d["lin"], d["neutral"])
        return d["blocks"]

    def kernel_data(self, mi: int):
        """The compiled kernel's layout for mesh instance ``mi`` (``backend="kernel"``), built on first use."""
        d = self.inst[mi]
        if "kernel" not in d:
            from .kernel import KernelData

            cp = self.coords[self.model.meshes[mi].coord]
            params = None
            if cp.n_t:
                params = {"ch0": cp.ch0, "ch1": np.where(cp.ch1 == _NO_CH, -1, cp.ch1), "lo": cp.lo, "hi": cp.hi,
                          "c0": cp._clip0, "scale": cp.scale}
            d["kernel"] = KernelData(cp.target_indices, cp.target_disp, d["lin"], d["neutral"], params)
        return d["kernel"]

    def _fill_points(self, flat: np.ndarray, w32: np.ndarray, blocks) -> None:
        _gemm.fill_points(flat, w32, blocks)

    def check_output(self, t: int, exact: bool) -> None:
        """Refuse (LimitError, before allocating) a chunk of ``t`` frames whose points (T × N × 12 bytes per
        mesh instance) and weights (T × targets × 8 bytes, twice) exceed the memory budget (issue #29)."""
        points = sum(self.coords[m.coord].neutral.shape[0] for m in self.model.meshes)
        targets = sum(cp.n_t for cp in self.coords)
        need = t * (points * FRAME_POINT_BYTES + targets * 16)
        limits = self.model.options.get("limits") or default_limits()
        if need > limits.memory_budget:
            raise LimitError(f"decoding {t} frames of {points} points ({len(self.model.meshes)} mesh instances) and "
                             f"{targets} morph targets needs about {need} bytes, more than the memory budget of "
                             f"{limits.memory_budget} bytes (Limits.memory_budget, MPEG4FA_MEMORY_BUDGET; decode "
                             f"to .npz streams in chunks)", source=self.model.source)

    # ---------------------------------------------------------------- one chunk
    def run(self, amp: np.ndarray, frame_numbers: np.ndarray, times: np.ndarray, fps: float,
            diags: list[Diagnostic], exact: bool = True, backend: str = "auto", source: str | None = None,
            record_lines: np.ndarray | None = None) -> Animation:
        """Decode one chunk of channel amplitudes amp (T, N_CHANNELS + 1).  ``backend``: "kernel" (the compiled
        kernel, :mod:`mpeg4fa.animate.kernel`), "numpy" (float32 GEMMs) or "auto" (the kernel when built).

        Quiet (issue #29): points or transform fields that leave the float32/float64 range for extreme
        values are a ValidationError at the frame's record (``source``, ``record_lines``), never a warning."""
        self.check_output(amp.shape[0], exact)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
            anim = self._run(amp, frame_numbers, times, fps, diags, exact, backend)
            _check_finite(anim, source or self.model.source, record_lines, anim.meta.pop("finite_meshes", ()))
        return anim

    def _run(self, amp: np.ndarray, frame_numbers: np.ndarray, times: np.ndarray, fps: float,
             diags: list[Diagnostic], exact: bool, backend: str) -> Animation:
        from . import calibrate as _calibrate

        use_kernel = _calibrate.resolve(backend, amp.shape[0]) == "kernel"
        variant, stream = _calibrate.preferred() if use_kernel else (None, False)
        model = self.model
        t = amp.shape[0]
        # every Transform's fields (only=None: none is left out)
        fields = cast("list[tuple[np.ndarray, np.ndarray, np.ndarray]]", self.transform_fields(amp, frame_numbers, diags))
        # the kernel computes its weights itself (per block, in its threads); the exact form's float64
        # weights are then computed when first read (DeformedCoord.weights)
        weights: list[np.ndarray | None] = [None] * len(self.coords)
        w32: list[np.ndarray | None] = [None] * len(self.coords)
        if not use_kernel:
            lengths = [cp.lengths(amp) if cp.n_t else np.zeros((t, 0)) for cp in self.coords]
            weights = list(lengths)
            w32 = [(w * cp.scale).astype(np.float32) for w, cp in zip(lengths, self.coords)]
        affines: dict[int, tuple[np.ndarray, np.ndarray]] = {}

        def chain_affine(chain: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
            lin = np.broadcast_to(np.eye(3), (t, 3, 3))
            off = np.zeros((t, 3))
            for k in chain:
                if k not in affines:
                    tr = model.transforms[k]
                    tt, q, s = fields[k]
                    affines[k] = trs_affine(tt, q, s, tr.center, tr.scale_orientation)
                li, oi = affines[k]
                off = (lin @ oi[..., None])[..., 0] + off
                lin = lin @ li
            return lin, off

        meshes = []
        finite: set[int] = set()         # meshes whose points the kernel found finite (no second pass, D10)
        for mi, m in enumerate(model.meshes):
            cp = self.coords[m.coord]
            d = self.inst[mi]
            n = cp.neutral.shape[0]
            pts = _buffers.empty((t, n, 3), np.float32)      # large outputs: recycled pages (buffers.py)
            if use_kernel:
                kd = self.kernel_data(mi)
                if cp.n_t:
                    if kd.fill(pts.reshape(t, 3 * n), amp, variant=variant, stream=stream) and not d["animated"]:
                        finite.add(mi)
                else:
                    pts[...] = d["neutral"]
                    if not d["animated"]:
                        finite.add(mi)
            else:
                self._fill_points(pts.reshape(t, 3 * n), cast(np.ndarray, w32[m.coord]), self.blocks(mi))
            if d["animated"]:
                lin, off = chain_affine(m.chain)
                _apply_affine(pts, lin, off)
            meshes.append(AnimatedMesh(name=m.name, faces=m.faces, points=pts, coord=m.coord,
                                       transform=m.transform, color=m.color, vertex_colors=m.vertex_colors,
                                       texcoords=m.texcoords))
        coords = []
        if exact:
            coords = [DeformedCoord(neutral=cp.neutral.astype(np.float32), targets=cp.targets, weights=w,
                                    weights_fn=None if w is not None else _lazy_lengths(cp, amp, t))
                      for cp, w in zip(self.coords, weights)]
        tracks = [TransformTrack(name=tr.name, parent=tr.parent, center=tr.center.copy(),
                                 scale_orientation=tr.scale_orientation.copy(), translation=f[0], rotation=f[1],
                                 scale=f[2], animated=self.animated[k])
                  for k, (tr, f) in enumerate(zip(model.transforms, fields))]
        fp = model.feature_points.copy() if model.fp_present.any() else None
        ran: dict[str, Any] = {"backend": "kernel" if use_kernel else "numpy", "finite_meshes": finite}
        if use_kernel:
            ran["kernel_variant"] = variant
            ran["kernel_streaming"] = bool(stream)
        return Animation(frame_numbers=np.asarray(frame_numbers, np.int64), times=np.asarray(times, np.float64),
                         fps=float(fps), meshes=meshes, coords=coords, transforms=tracks, warnings=diags,
                         feature_points=fp, meta=ran)


def _lazy_lengths(cp: _CoordPlan, amp: np.ndarray, t: int):
    """The exact form's weights ℓ (T, n_t) float64 of one Coordinate, computed when first read."""
    return (lambda: cp.lengths(amp)) if cp.n_t else (lambda: np.zeros((t, 0)))


def _apply_affine(pts: np.ndarray, lin: np.ndarray, off: np.ndarray, frames: int = 32) -> None:
    """pts (T, N, 3) float32 ← pts @ lin[t]ᵀ + off[t] in place, a few frames at a time (no second
    full-size array; the temporary stays small)."""
    lin_t = np.ascontiguousarray(lin.transpose(0, 2, 1), dtype=np.float32)
    off32 = off.astype(np.float32)[:, None, :]
    t = pts.shape[0]
    buf = np.empty((min(frames, t),) + pts.shape[1:], np.float32)
    for s0 in range(0, t, frames):
        s1 = min(t, s0 + frames)
        b = buf[: s1 - s0]
        np.matmul(pts[s0:s1], lin_t[s0:s1], out=b)
        np.add(b, off32[s0:s1], out=pts[s0:s1])


#: the decoder's plans, per model (weakly: a model's plans go with it) and per option key; a FaceModel is
#: immutable once built (issue 17), so a plan never goes stale
_PLANS: weakref.WeakKeyDictionary[FaceModel, dict[tuple, Any]] = weakref.WeakKeyDictionary()
_PLANS_LOCK = threading.Lock()


def model_cache(model: FaceModel) -> dict[tuple, Any]:
    """The animate package's cache for ``model`` (plans, checked option sets), dropped with the model."""
    with _PLANS_LOCK:
        got = _PLANS.get(model)
        if got is None:
            got = _PLANS[model] = {}
        return got


def plan_for(model: FaceModel, beyond: str = "extrapolate", table_units: str = "fapu",
             transform_units: str = "fapu") -> _Plan:
    """The compiled plan of ``model`` for these unit/beyond options (built on first use, then cached)."""
    cache = model_cache(model)
    key = ("plan", beyond, table_units, transform_units)
    p = cache.get(key)
    if p is None:
        p = cache[key] = _Plan(model, beyond, table_units, transform_units)
    return p


_plan = plan_for
