"""The live page's face: a stream-independent GLB and the morph weights of any FAP frame on it.

The player does not re-implement the decoder (FAPU, intervals, high-level FAPs, mirroring, D3–D7): the server
decodes each arriving piece of FAP frames with :func:`mpeg4fa.animate.decode_iter` (held values carried from
piece to piece, D6) and sends, with the FAP values, the weights of the page's morph targets and the Transform
nodes' TRS.  The GLB's targets per Coordinate are

* the model's exact targets (one per table, FaceDefMesh and interval) when there are at most ``max_targets``,
  each scaled by its interval length σ_j (so that its weight, the overlap length / σ_j, lies in [−1, 1]);
* otherwise the top ``max_targets`` principal directions of the scaled targets (the web profile's
  ``basis="model"`` with W = I, :mod:`mpeg4fa.web.profile`): with Δ' (K, 3V) the scaled deltas and
  G = Δ'Δ'ᵀ = V S² Vᵀ, the targets are B = V_kᵀ Δ' and a frame's weights ω = (w / σ) · V_k, the orthogonal
  projection of the exact displacement onto span(B).  The reconstruction error of a stream is measured by
  :meth:`LiveFace.error`.

Names: target j of live Coordinate c is ``live_c{c}_{j}`` (the page maps morph-target names to weights).
"""

from __future__ import annotations

import collections
import io
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from ..errors import ValidationError

#: weight of the identity rows in the SVD's training matrix (every target direction counts a little).
REGULARISE = 0.05
#: σ for an open interval (unbounded end): FAP units that a weight of 1 stands for.
OPEN_SPAN = 1000.0


@dataclass
class _Coord:
    coord: int
    names: list[str]
    union: np.ndarray           # (V,) moved vertices
    delta: Any                  # sparse (K, 3V) scaled deltas Δ'
    sigma: np.ndarray           # (K,)
    proj: np.ndarray            # (K, k): ω = (w / σ) @ proj ... folded: ω = w @ (proj / σ[:, None])
    basis: np.ndarray           # (k, 3V) targets B
    method: str


def training_stream(fps: float = 25.0) -> Any:
    """What the SVD basis is fitted to (besides α·I): the English phoneme set's consonants between vowels
    (coarticulated by :func:`mpeg4fa.speech.lipsync`), with visual prosody and the six expressions (FAP 2) at
    full intensity, then each expression held while speaking."""
    from ..fap.stream import FapStream
    from ..prosody import apply_prosody, from_timings
    from ..speech import lipsync
    from ..speech.phonemes import load_phoneme_set
    from ..speech.timings import Timings

    pset = load_phoneme_set("en")
    vowels = [p for p, ph in pset.phonemes.items() if ph.is_vowel]
    cons = [p for p, ph in pset.phonemes.items() if not ph.is_vowel and p != "_"]
    labels = ["_"]
    for i, c in enumerate(cons):
        labels += [c, vowels[i % len(vowels)], c, vowels[(i * 7 + 3) % len(vowels)]]
    labels += vowels + ["_"]
    dur = 0.09
    start = np.arange(len(labels)) * dur
    timings = Timings(labels, start, start + dur, alphabet="ipa", source="<live training>")
    speech = lipsync(timings, fps=fps, lang=pset)
    apply_prosody(speech, from_timings(timings, lang=pset), seed=0)
    expr = FapStream.empty(6 * 10, fps)
    for k in range(6):
        rows = slice(10 * k, 10 * k + 10)
        expr.mask[rows, 1] = True
        expr.expression[rows, 0] = k + 1
        expr.expression[rows, 1] = np.linspace(6, 63, 10).astype(np.int16)
    both = FapStream.concatenate([speech, expr])
    both.frame_numbers = np.arange(both.n_frames, dtype=np.int64)
    return both


def _pieces(queue: collections.deque) -> Iterator[Any]:
    while True:
        if not queue:
            return
        yield queue.popleft()


class LiveFace:
    """A face model prepared for live streaming.

    model: a FaceModel, a path, or None (the default model).  max_targets: most morph targets per mesh
    (64, the web profile's default).  meters_per_unit: the model unit (0.001: mm).  ``glb`` (bytes): the page's
    GLB; ``camera``: the player's initial camera; ``transforms``: the glTF node names of the Transform tracks.
    """

    def __init__(self, model: Any = None, *, max_targets: int = 64, meters_per_unit: float = 0.001,
                 fps: float = 25.0) -> None:
        from ..animate import decode
        from ..export._common import unique_names
        from ..fap.stream import FapStream
        from ..model import load_model
        from ..web.profile import _delta_matrix

        if max_targets < 1:
            raise ValidationError(f"max_targets = {max_targets} must be >= 1")
        self.model = load_model(model) if model is None or isinstance(model, (str, bytes)) or hasattr(
            model, "__fspath__") else model
        self.max_targets = int(max_targets)
        self.meters_per_unit = float(meters_per_unit)
        neutral = decode(self.model, FapStream.empty(1, fps))
        trained = decode(self.model, training_stream(fps))
        train = {c: np.asarray(dc.weights, np.float64) for c, dc in enumerate(trained.coords) if dc.targets}
        self.coords: list[_Coord] = []
        for c, dc in enumerate(neutral.coords):
            if not dc.targets:
                continue
            lo = np.array([float(t.lo) for t in dc.targets])
            hi = np.array([float(t.hi) for t in dc.targets])
            with np.errstate(invalid="ignore"):
                span = hi - lo
            sigma = np.where(np.isfinite(span) & (span > 0), span, OPEN_SPAN)
            idx = [np.asarray(t.indices, np.int64) for t in dc.targets]
            dls = [np.asarray(t.deltas, np.float64) * s for t, s in zip(dc.targets, sigma)]
            union, delta = _delta_matrix(idx, dls)
            k_all = len(idx)
            if k_all <= self.max_targets:
                proj, method = np.eye(k_all), "exact"
            else:
                proj, method = self._svd(delta, train[c] / sigma), "svd"
            cm = proj if method == "exact" else self._cmat
            basis = np.asarray((delta.T @ cm).T)                       # (k, 3V)
            names = [f"live_c{c}_{j}" for j in range(proj.shape[1])]
            self.coords.append(_Coord(c, names, union, delta, sigma, proj / sigma[:, None], basis, method))
        self._neutral = neutral
        self.transforms = unique_names([tr.name for tr in neutral.transforms], "transform")
        self.fps = float(fps)
        self._glb: bytes | None = None

    # -- the page's files ----------------------------------------------------------------------------------
    def _svd(self, delta: Any, w_train: np.ndarray) -> np.ndarray:
        """The (K, k) map from scaled exact weights to the page's weights: the best rank-k basis of the
        training displacements [W; α·I]·Δ' and the least-squares projection ω = w'·G·C·S⁻² onto it."""
        from ..web.profile import _truncated_basis

        k_all = delta.shape[0]
        gram = (delta @ delta.T).toarray()
        w = np.vstack([w_train, REGULARISE * np.eye(k_all)])
        cmat, s2, _ = _truncated_basis(w, gram, self.max_targets)
        self._cmat = cmat
        return (gram @ cmat) / s2

    @property
    def glb(self) -> bytes:
        """The GLB (neutral face, the live targets, no animation needed), built once."""
        if self._glb is None:
            from ..export import gltf

            targets = {}
            for lc in self.coords:
                k = lc.basis.shape[0]
                targets[lc.coord] = (lc.names, [lc.union] * k, [lc.basis[j].reshape(-1, 3).astype(np.float32)
                                                                 for j in range(k)],
                                     np.zeros((1, k), np.float32), None, None)
            doc, parts = gltf.build(self._neutral, coord_targets=targets, meters_per_unit=self.meters_per_unit,
                                    diagnostics=[], extra_meta={"form": "live"})
            buf = io.BytesIO()
            gltf.write_glb(buf, gltf.to_dict(doc), parts)
            self._glb = buf.getvalue()
        return self._glb

    @property
    def camera(self) -> dict[str, Any]:
        from ..web.site import player_camera

        return player_camera(self._neutral, self.meters_per_unit)

    def info(self) -> dict[str, Any]:
        """What the page needs besides the GLB: targets per live coord, transform names, camera, fps."""
        return {"coords": [{"coord": lc.coord, "targets": len(lc.names), "method": lc.method}
                           for lc in self.coords],
                "transforms": self.transforms, "camera": self.camera, "fps": self.fps,
                "targets_max": max((len(lc.names) for lc in self.coords), default=0),
                "max_targets": self.max_targets}

    # -- frames ----------------------------------------------------------------------------------------------
    def held(self) -> "HeldDecoder":
        """A decoder that carries the held FAP values from piece to piece (D6): one per live channel."""
        return HeldDecoder(self.model)

    def weights(self, anim: Any) -> list[np.ndarray]:
        """Per live coord, (T, k) float32 weights of the page's targets for a decoded chunk."""
        return [(np.asarray(anim.coords[lc.coord].weights, np.float64) @ lc.proj).astype(np.float32)
                for lc in self.coords]

    def trs(self, anim: Any) -> np.ndarray:
        """(T, n_transforms, 10) float32: glTF node A's translation, rotation (x, y, z, w) and scale per
        Transform (the exporter's T·C·R·SR·S form: translation + centre, R·SR)."""
        from ..export._common import axis_angle_to_quat, quat_mul, quat_normalize

        out = np.zeros((anim.n_frames, len(anim.transforms), 10), np.float32)
        for i, tr in enumerate(anim.transforms):
            sr = axis_angle_to_quat(np.asarray(tr.scale_orientation, np.float64).reshape(4))
            out[:, i, :3] = np.asarray(tr.translation, np.float64) + np.asarray(tr.center, np.float64).reshape(3)
            out[:, i, 3:7] = quat_normalize(quat_mul(quat_normalize(np.asarray(tr.rotation, np.float64)), sr[None]))
            out[:, i, 7:] = np.asarray(tr.scale, np.float64)
        return out

    def frames(self, stream: Any, t0: float = 0.0, held: "HeldDecoder | None" = None, decimals: int = 4
               ) -> list[dict[str, Any]]:
        """The frame messages of ``stream`` (decoded from neutral, or as the next piece of ``held``): ``{"type": "frame", "i", "t", "w",
        "tr", "fap"}`` with ``t`` = ``t0`` + the frame's time (s), ``w`` the weights per live coord, ``tr`` the
        Transform TRS (10 floats each) and ``fap`` the transmitted low-level FAPs as ``[[id, value], ...]``."""
        if held is None:
            from ..animate import decode

            anim = decode(self.model, stream)
        else:
            anim = held.decode(stream)
        ws = self.weights(anim)
        trs = np.round(self.trs(anim).astype(np.float64), 5)
        out = []
        times = stream.times
        for k in range(stream.n_frames):
            cols = np.flatnonzero(stream.mask[k, 2:]) + 2
            out.append({"type": "frame", "i": int(stream.frame_numbers[k]), "t": round(float(t0 + times[k]), 4),
                        "w": [np.round(w[k].astype(np.float64), decimals).tolist() for w in ws],
                        "tr": trs[k].tolist(),
                        "fap": [[int(c + 1), round(float(stream.values[k, c]), 2)] for c in cols]})
        return out

    def error(self, stream: Any) -> tuple[float, float]:
        """Max and RMS per-vertex error (model units) of the page's targets against the exact form over
        ``stream`` (decoded from neutral, independently of the live state)."""
        from ..animate import decode
        from ..web.profile import _measure

        anim = decode(self.model, stream)
        worst, sq, n = 0.0, 0.0, 0
        for lc, om in zip(self.coords, self.weights(anim)):
            w = np.asarray(anim.coords[lc.coord].weights, np.float64) / lc.sigma
            e_max, e_rms = _measure(w, lc.delta, om, lc.basis)
            cnt = w.shape[0] * len(lc.union)
            worst, sq, n = max(worst, e_max), sq + e_rms ** 2 * cnt, n + cnt
        return worst, (sq / n) ** 0.5 if n else 0.0


class HeldDecoder:
    """Decodes consecutive FapStream pieces with :func:`mpeg4fa.animate.decode_iter`'s piece mode, so the
    values a piece does not transmit are held from the previous ones (D6), in O(piece) memory."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self._queue: collections.deque = collections.deque()
        self._gen: Iterator[Any] | None = None

    def decode(self, piece: Any) -> Any:
        """The Animation of ``piece`` (its frames only)."""
        from ..animate import decode_iter

        self._queue.append(piece)
        if self._gen is None:
            self._gen = decode_iter(self.model, _pieces(self._queue), chunk=1 << 30)
        return next(self._gen)
