"""The FAP interpreter: FaceModel × FapStream → Animation (D3–D7, D9–D11, D16, D17).

Per frame (DECISIONS.md "order of evaluation"): check values (D10) → fill untransmitted FAPs (D6) → mirror
(D7) → channel amplitudes (D5) → mesh weights ℓ_j(P) (D3) and Transform fields (D4) → Face-frame points (D9).

The geometry (weights ℓ_j(P), GEMMs, Transforms) lives in :mod:`mpeg4fa.animate.plan`; this module turns
streams into channel amplitudes, collects the diagnostics and yields :class:`Animation` chunks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from .. import options as _options, spec
from ..errors import Diagnostic, ValidationError
from ..fap.stream import FapStream
from ..model import tables as _tab
from ..model.facemodel import FaceModel
from . import values as _val
from .animation import AnimatedMesh, Animation, DeformedCoord, TransformTrack
from .plan import _Plan, _plan, model_cache

DEFAULT_CHUNK = 1024
#: batch-geometry backends: "auto" = the faster of the compiled kernel and numpy on this machine, as measured
#: (mpeg4fa.animate.calibrate); "kernel"; "numpy" (GEMMs); same results to float32 rounding
BACKENDS = _options.choices("backend")
#: the decode options (``mpeg4fa.options``, stage "decode"): unmasked, beyond, table_units, ... backend
DECODE_OPTIONS = _options.names("decode")


def _check_options(opts: dict[str, Any]) -> None:
    """Each option's value checked against the one table (a bad value names its decision)."""
    _options.checked(opts)


def _missing_table_warnings(model: FaceModel, stream: FapStream, amp: np.ndarray,
                            seen: set[tuple[str, int]] | None = None) -> list[Diagnostic]:
    """D11: once per FAP / viseme / expression with a non-zero amplitude but no table (``seen`` carries the
    items already reported across stream pieces)."""
    keys = model.table_keys()
    seen = set() if seen is None else seen
    items: list[tuple[tuple[str, int], str, np.ndarray]] = []
    for f in range(3, 69):
        if (f, 0) not in keys:
            items.append((("fap", f), f"FAP {f} ({spec.FAP_NAMES[f]})", amp[:, f - 1] != 0))
    for v in range(1, 15):
        if (1, v) not in keys:
            a = np.maximum(amp[:, _tab.viseme_channel(v, 0)], amp[:, _tab.viseme_channel(v, 1)])
            items.append((("viseme", v), f"viseme {v} ({spec.viseme(v).label})", a > 0))
    for e in range(1, 7):
        if (2, e) not in keys:
            a = np.maximum(amp[:, _tab.expression_channel(e, 0)], amp[:, _tab.expression_channel(e, 1)])
            items.append((("expression", e), f"expression {e} ({spec.expression(e).name})", a > 0))
    out = []
    rl = stream.record_lines
    for key, what, used in items:
        if key in seen:
            continue
        nz = np.flatnonzero(used)
        if not nz.size:
            continue
        seen.add(key)
        i = int(nz[0])
        line = int(rl[i]) if rl is not None and i < len(rl) and rl[i] > 0 else None
        extra = {}
        tok = _value_token(stream, i, key)
        if tok is not None:
            extra["token"] = tok
        out.append(Diagnostic(f"{what} has no FaceDefTables in {model.name}; it has no effect (first used in frame "
                              f"{int(stream.frame_numbers[i])})", stream.source, line, code="D11", extra=extra))
    return out


def _value_token(stream: FapStream, i: int, key: tuple[str, int]) -> int | None:
    """0-based index, in record i's .fap value line (D14.7: frame number, 4 FAP 1 values, 6 FAP 2 values, one per
    masked FAP 3..68), of the token that transmits ``key`` — or None if record i does not transmit it.  Lets the
    CLI point a D11 warning at its column (single-value FAP 1 lines are recognised there)."""
    m = stream.mask[i]
    kind, n = key
    if kind == "fap":
        if not m[n - 1]:
            return None
        return 1 + 4 * int(m[0]) + 6 * int(m[1]) + int(np.count_nonzero(m[2:n - 1]))
    if kind == "viseme":
        if not m[0]:
            return None
        return 1 if int(stream.viseme[i, 0]) == n else 2
    if not m[1]:
        return None
    return 1 + 4 * int(m[0]) + (0 if int(stream.expression[i, 0]) == n else 2)


def _stream_checks(stream: FapStream, range_check: str) -> list[Diagnostic]:
    """D10 via ``mpeg4fa.fap.check_values``; its warnings are kept only for streams made in code (a stream
    read from a file was checked, with positions, by its reader)."""
    from ..fap.checks import check_values

    found = list(check_values(stream, range_check))
    from_file = stream.record_lines is not None and bool(np.any(np.asarray(stream.record_lines) > 0))
    return [] if from_file else found


def prepare(model: FaceModel, stream: FapStream, opts: dict[str, Any]) -> tuple[np.ndarray, list[Diagnostic]]:
    """D10 → D6 → D7 → D5 for the whole stream: channel amplitudes (T, N_CHANNELS + 1) and diagnostics."""
    diags = _stream_checks(stream, opts["range_check"])
    low = _val.fill(stream.mask, stream.values, stream.frame_numbers, opts["unmasked"])
    low[:, :2] = 0.0
    if opts["mirror"] is not False:
        low = _val.mirror(low, np.asarray(stream.mask.any(axis=0)), opts["mirror"])
    vis = _val.fill_categorical(stream.mask[:, 0], np.asarray(stream.viseme), opts["unmasked"])
    expr = _val.fill_categorical(stream.mask[:, 1], np.asarray(stream.expression), opts["unmasked"])
    amp = _val.amplitudes(low, vis, expr, opts["highlevel_amplitude"])
    diags += _missing_table_warnings(model, stream, amp)
    init = np.nonzero(stream.mask[:, 1] & (np.asarray(stream.expression)[:, 4] == 1))[0]
    if init.size:
        diags.append(Diagnostic(f"init_face = 1 (first in frame {int(stream.frame_numbers[init[0]])}) does not "
                                "re-initialise the neutral face (D16)", stream.source, severity="info",
                                code="D16"))
    return amp, diags


def _check_missing_fapu(plan: _Plan, amp: np.ndarray) -> None:
    """D1: a model with a table that needs an unavailable FAPU (non-positive distance, or a missing point per
    D12) cannot be decoded, whatever the stream holds; the error names the first such FAP's FAPU.  (Explicit
    ``fapu`` or model units for that table kind avoid it.)"""
    for f, err in sorted(plan.missing.items()):
        raise err


def _defaults(**kw: Any) -> dict[str, Any]:
    opts = _options.defaults("decode")
    _options.check_keywords("decode", kw, opts)
    opts.update(kw)
    _check_options(opts)
    return opts


def _resolve_stream(model: FaceModel, stream: FapStream | None, opts: dict[str, Any]
                    ) -> tuple[FapStream, list[Diagnostic]]:
    diags: list[Diagnostic] = []
    node = model.fap_node
    if stream is None:
        if node is None:
            raise ValidationError("no FAP stream given and the scene's Face has no FAP node (D17)", model.source)
        return _val.scene_fap_stream(node, model.source, opts["strict_bifs"]), diags
    if node is not None and node.fields:
        pos = model.face.where("fap")
        diags.append(Diagnostic("the scene's FAP node is ignored: the stream's values are used (D17)",
                                pos.source if pos else model.source, pos.line if pos else None,
                                pos.col if pos else None, code="D17"))
    return stream, diags


def _lines(stream: FapStream, a: int, b: int) -> np.ndarray | None:
    rl = getattr(stream, "record_lines", None)
    return None if rl is None or len(rl) < b else np.asarray(rl[a:b])


def decode_iter(model: FaceModel, stream: FapStream | Iterable[FapStream] | None = None, *,
                chunk: int = DEFAULT_CHUNK, exact: bool = True, **options: Any) -> Iterator[Animation]:
    """Decode in chunks of ``chunk`` frames; yields :class:`Animation` chunks (memory independent of the
    stream's length beyond its O(T × 68) FAP values).  The first chunk carries the stream-wide diagnostics;
    every chunk's ``meta`` has ``n_frames_total`` and ``chunk_start``.  ``stream`` may also be an iterable of
    FapStream pieces (``mpeg4fa.fap.iter_fap``): with ``unmasked`` "hold"/"zero" and no mirroring they are
    decoded one by one in O(piece) memory (``n_frames_total`` is then None, and the pieces' reader warnings
    come with their chunks); "interpolate" and ``mirror`` scan the whole input, so the pieces are joined."""
    opts = _defaults(**options)
    if not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValidationError(f"chunk must be an integer ≥ 1, not {chunk!r}")
    if stream is not None and not isinstance(stream, FapStream):
        if opts["unmasked"] != "interpolate" and opts["mirror"] is False:
            yield from _decode_pieces(model, stream, chunk, exact, opts)
            return
        stream = concat_streams(list(stream))
    stream, diags = _resolve_stream(model, stream, opts)
    plan = _plan(model, opts["beyond"], opts["table_units"], opts["transform_units"])
    amp, d2 = prepare(model, stream, opts)
    _check_missing_fapu(plan, amp)
    diags = list(model.warnings) + diags + d2
    total = stream.n_frames
    times = stream.times
    meta = {"model": model.source, "stream": stream.source, "options": dict(opts), "n_frames_total": total}
    start = 0
    first = True
    while first or start < total:
        stop = min(total, start + chunk)
        chunk_diags = diags if first else []
        anim = plan.run(amp[start:stop], stream.frame_numbers[start:stop], times[start:stop], stream.fps,
                        chunk_diags, exact=exact, backend=opts["backend"], source=stream.source,
                        record_lines=_lines(stream, start, stop))
        anim.meta = dict(meta, chunk_start=start, **anim.meta)
        yield anim
        first = False
        start = stop


def _decode_pieces(model: FaceModel, pieces: Iterable[FapStream], chunk: int, exact: bool, opts: dict[str, Any]
                   ) -> Iterator[Animation]:
    """True streaming for "hold"/"zero" without mirroring: each piece (e.g. from ``mpeg4fa.fap.iter_fap``) is
    decoded with the held values carried over, so memory is O(piece) whatever the stream's length (D6)."""
    plan = _plan(model, opts["beyond"], opts["table_units"], opts["transform_units"])
    held_low = np.zeros(68)
    held_mask = np.zeros(68, bool)
    held_vis = np.zeros(4, np.int64)
    held_expr = np.zeros(6, np.int64)
    seen: set[tuple[str, int]] = set()
    first = True
    start = 0
    node = model.fap_node
    for piece in pieces:
        diags: list[Diagnostic] = []
        if first:
            diags += list(model.warnings)
            if node is not None and node.fields:
                pos = model.face.where("fap")
                diags.append(Diagnostic("the scene's FAP node is ignored: the stream's values are used (D17)",
                                        pos.source if pos else model.source, pos.line if pos else None,
                                        pos.col if pos else None, code="D17"))
        diags += _stream_checks(piece, opts["range_check"])
        t = piece.n_frames
        if opts["unmasked"] == "hold":
            mask = np.vstack([held_mask[None], piece.mask])
            vals = np.vstack([held_low[None], np.asarray(piece.values, np.float64)])
            low = _val.fill(mask, vals, np.arange(t + 1), "hold")[1:]
            vm = np.concatenate([[True], piece.mask[:, 0]])
            vis = _val.fill_categorical(vm, np.vstack([held_vis[None], piece.viseme]), "hold")[1:]
            em = np.concatenate([[True], piece.mask[:, 1]])
            expr = _val.fill_categorical(em, np.vstack([held_expr[None], piece.expression]), "hold")[1:]
            if t:
                held_low, held_vis, held_expr = low[-1].copy(), vis[-1].copy(), expr[-1].copy()
                held_mask |= piece.mask.any(axis=0)
        else:
            low = _val.fill(piece.mask, piece.values, piece.frame_numbers, "zero")
            vis = _val.fill_categorical(piece.mask[:, 0], np.asarray(piece.viseme), "zero")
            expr = _val.fill_categorical(piece.mask[:, 1], np.asarray(piece.expression), "zero")
        low[:, :2] = 0.0
        amp = _val.amplitudes(low, vis, expr, opts["highlevel_amplitude"])
        _check_missing_fapu(plan, amp)
        diags += _missing_table_warnings(model, piece, amp, seen)
        init = np.nonzero(piece.mask[:, 1] & (np.asarray(piece.expression)[:, 4] == 1))[0]
        if init.size and ("init", 0) not in seen:
            seen.add(("init", 0))
            diags.append(Diagnostic(f"init_face = 1 (first in frame {int(piece.frame_numbers[init[0]])}) does not "
                                    "re-initialise the neutral face (D16)", piece.source, severity="info",
                                    code="D16"))
        diags += list(piece.warnings)
        times = piece.times
        meta = {"model": model.source, "stream": piece.source, "options": dict(opts), "n_frames_total": None}
        for a in range(0, max(t, 1), chunk):
            b = min(t, a + chunk)
            anim = plan.run(amp[a:b], piece.frame_numbers[a:b], times[a:b], piece.fps, diags if a == 0 else [],
                            exact=exact, backend=opts["backend"], source=piece.source,
                            record_lines=_lines(piece, a, b))
            anim.meta = dict(meta, chunk_start=start + a, **anim.meta)
            yield anim
        start += t
        first = False
    if first:
        raise ValidationError("no FAP stream pieces given")


def decode(model: FaceModel, stream: FapStream | None = None, *, unmasked: str = "hold",
           beyond: str = "extrapolate", table_units: str = "fapu", transform_units: str = "fapu",
           highlevel_amplitude: str = "raw", mirror: bool | str = False, range_check: str = "default",
           strict_bifs: bool = False, exact: bool = True, backend: str = "auto", **unknown: Any) -> Animation:
    """Decode ``stream`` on ``model`` (see the module docstring and DECISIONS.md D3–D7, D9–D11, D16, D17).

    ``stream=None`` decodes the scene's FAP node as one frame (D17).  Returns an :class:`Animation` with
    (T, N, 3) float32 Face-frame points per mesh instance, and (``exact=True``) the morph-target form.
    The options are those of :data:`mpeg4fa.options.OPTIONS` (stage "decode"); an unknown keyword raises
    :class:`mpeg4fa.options.OptionError` naming the valid ones.
    """
    if unknown:
        _options.check_keywords("decode", unknown, DECODE_OPTIONS + ("exact",))
    opts = dict(unmasked=unmasked, beyond=beyond, table_units=table_units, transform_units=transform_units,
                highlevel_amplitude=highlevel_amplitude, mirror=mirror, range_check=range_check,
                strict_bifs=strict_bifs, backend=backend)
    n = stream.n_frames if stream is not None else 1
    chunks = list(decode_iter(model, stream, chunk=max(n, 1), exact=exact, **opts))
    return chunks[0] if len(chunks) == 1 else concat_animations(chunks)


def concat_streams(parts: list[FapStream]) -> FapStream:
    """Join FapStream pieces (same fps) into one stream."""
    if not parts:
        raise ValidationError("no FAP stream pieces given")
    p0 = parts[0]
    rl = None
    if all(p.record_lines is not None for p in parts):
        rl = np.concatenate([p.record_lines for p in parts])
    return FapStream(fps=p0.fps, frame_numbers=np.concatenate([p.frame_numbers for p in parts]),
                     mask=np.concatenate([p.mask for p in parts]), values=np.concatenate([p.values for p in parts]),
                     viseme=np.concatenate([p.viseme for p in parts]),
                     expression=np.concatenate([p.expression for p in parts]), name=p0.name, version=p0.version,
                     source=p0.source, record_lines=rl, warnings=[w for p in parts for w in p.warnings])


def _joined_weights(parts: list[DeformedCoord]) -> Callable[[], np.ndarray]:
    """The weights (T, K) of chunks' coordinates joined along time, computed when first read."""
    return lambda: np.concatenate([p.weights for p in parts])


def concat_animations(chunks: list[Animation]) -> Animation:
    """Join Animation chunks from :func:`decode_iter` into one."""
    a0 = chunks[0]
    meshes = [AnimatedMesh(name=m.name, faces=m.faces, points=np.concatenate([c.meshes[i].points for c in chunks]),
                           coord=m.coord, transform=m.transform, color=m.color, vertex_colors=m.vertex_colors,
                           texcoords=m.texcoords) for i, m in enumerate(a0.meshes)]
    # the joined weights are computed when first read, from the chunks' coordinates only (not the chunks:
    # their points are copied above and must not be kept alive)
    coords = [DeformedCoord(neutral=dc.neutral, targets=dc.targets,
                            weights_fn=_joined_weights([c.coords[i] for c in chunks]))
              for i, dc in enumerate(a0.coords)]
    tracks = [TransformTrack(name=tr.name, parent=tr.parent, center=tr.center, scale_orientation=tr.scale_orientation,
                             translation=np.concatenate([c.transforms[i].translation for c in chunks]),
                             rotation=np.concatenate([c.transforms[i].rotation for c in chunks]),
                             scale=np.concatenate([c.transforms[i].scale for c in chunks]), animated=tr.animated)
              for i, tr in enumerate(a0.transforms)]
    return Animation(frame_numbers=np.concatenate([c.frame_numbers for c in chunks]),
                     times=np.concatenate([c.times for c in chunks]), fps=a0.fps, meshes=meshes, coords=coords,
                     transforms=tracks, warnings=[w for c in chunks for w in c.warnings],
                     meta=dict(a0.meta), feature_points=a0.feature_points)


def _frame_amplitudes(fap_values: Any, highlevel_amplitude: str) -> np.ndarray:
    """Channel amplitudes (1, N_CHANNELS + 1) of one frame given as a mapping (D5; D10's always-errors)."""
    if isinstance(fap_values, FapStream):
        st = fap_values
        low = np.where(st.mask, st.values.astype(np.float64), 0.0)
        low[:, :2] = 0
        return _val.amplitudes(low[:1], np.where(st.mask[:1, :1], st.viseme[:1], 0),
                               np.where(st.mask[:1, 1:2], st.expression[:1], 0), highlevel_amplitude)
    if highlevel_amplitude not in ("raw", "unit"):
        raise ValidationError(f"highlevel_amplitude must be 'raw' or 'unit', not {highlevel_amplitude!r} (D5)")
    a = np.zeros((1, _tab.N_CHANNELS + 1))
    row = a[0]
    scale = 1.0 / 63.0 if highlevel_amplitude == "unit" else 1.0
    for k, v in (fap_values or {}).items():
        if k == "viseme" or k == "expression":
            lim = (14, 14, 63, 1) if k == "viseme" else (6, 63, 6, 63, 1, 1)
            vals = [int(x) for x in v] + [0] * (len(lim) - len(v))
            for i, (x, hi) in enumerate(zip(vals, lim)):
                if not 0 <= x <= hi:
                    raise ValidationError(f"{k} field {i + 1} = {x} is outside 0..{hi} (D10)")
            if k == "viseme":
                v1, v2, b = vals[0], vals[1], vals[2]
                if v1:
                    row[_tab.viseme_channel(v1, 0)] += b * scale
                if v2:
                    row[_tab.viseme_channel(v2, 1)] += (63 - b) * scale
            else:
                e1, i1, e2, i2 = vals[:4]
                if e1:
                    row[_tab.expression_channel(e1, 0)] += i1 * scale
                if e2:
                    row[_tab.expression_channel(e2, 1)] += i2 * scale
            continue
        f = k if type(k) is int and 3 <= k <= 68 else spec.fap(k).id
        if f < 3:
            raise ValidationError(f"FAP {f} takes the 'viseme'/'expression' key, not a number (D5)")
        val = float(v)
        if not np.isfinite(val):
            raise ValidationError(f"FAP {f} ({spec.FAP_NAMES[f]}) value '{v}' is not a finite number (D10)")
        row[f - 1] = val
    return a


def deform_frame(model: FaceModel, fap_values: Any, *, beyond: str = "extrapolate", table_units: str = "fapu",
                 transform_units: str = "fapu", highlevel_amplitude: str = "raw") -> list[np.ndarray]:
    """Single-frame decode (``FaceModel.deform``): per mesh instance (N, 3) float32 Face-frame points.

    ``fap_values``: {fap_id: P, "viseme": (v1, v2, b[, def]), "expression": (e1, i1, e2, i2[, init, def])} or a
    FapStream (its first frame, transmitted values only).  Only D10's always-errors are checked here (speed:
    interactive use, the validator); ranges are the stream readers' business.
    """
    key = ("opts", beyond, table_units, transform_units, highlevel_amplitude)
    cache = model_cache(model)
    if key not in cache:
        _defaults(beyond=beyond, table_units=table_units, transform_units=transform_units,
                  highlevel_amplitude=highlevel_amplitude)
        cache[key] = True
    plan = _plan(model, beyond, table_units, transform_units)
    amp = _frame_amplitudes(fap_values, highlevel_amplitude)
    if plan.missing:
        _check_missing_fapu(plan, amp)
    return plan.deform(amp)
