"""Summaries of a :class:`FapStream` for ``mpeg4fa info X.fap``: :func:`describe` (JSON-able dict) and
:func:`describe_text` (the text the CLI prints)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .. import spec
from .checks import fmt_num
from .stream import FapStream


def describe(stream: FapStream | Iterable[FapStream]) -> dict:
    """A JSON-able summary of ``stream`` — a FapStream, or the chunks of one (:func:`~mpeg4fa.fap.iter_fap`),
    summarised one chunk at a time in memory bounded by the chunk size.

    Keys: ``source``, ``version``, ``name``, ``fps``, ``frames`` (number of records), ``first_frame``,
    ``last_frame`` (frame numbers, None when empty), ``duration`` (s, D6: (last frame + 1) / fps),
    ``gaps`` (number of skipped frame numbers), ``active_faps`` (one dict per low-level FAP masked in at
    least one record: ``fap``, ``name``, ``units``, ``group``, ``group_name``, ``frames`` (records where it is
    masked), ``min``, ``max``), ``fap1_frames``, ``fap2_frames``, ``visemes_used`` / ``expressions_used``
    (numbers selected with a select field ≠ 0, with their labels/names), ``warnings`` (strings).
    """
    chunks = [stream] if isinstance(stream, FapStream) else stream
    T = 0
    first: int | None = None
    last: int | None = None
    count = np.zeros(68, np.int64)
    vmin = np.full(68, np.inf)
    vmax = np.full(68, -np.inf)
    fap1 = fap2 = 0
    vis_used: set[int] = set()
    exp_used: set[int] = set()
    warnings: list[str] = []
    head: FapStream | None = None
    for c in chunks:
        head = head or c
        warnings.extend(str(d) for d in c.warnings)
        if not c.n_frames:
            continue
        mask = np.asarray(c.mask, bool)
        vals = np.asarray(c.values, np.float64)
        fn = np.asarray(c.frame_numbers, np.int64)
        T += c.n_frames
        first = int(fn[0]) if first is None else first
        last = int(fn[-1])
        count += mask.sum(axis=0)
        vmin = np.minimum(vmin, np.where(mask, vals, np.inf).min(axis=0))
        vmax = np.maximum(vmax, np.where(mask, vals, -np.inf).max(axis=0))
        fap1 += int(mask[:, 0].sum())
        fap2 += int(mask[:, 1].sum())
        vis_used.update(int(x) for x in np.unique(np.asarray(c.viseme)[mask[:, 0]][:, :2]) if x)
        exp_used.update(int(x) for x in np.unique(np.asarray(c.expression)[mask[:, 1]][:, [0, 2]]) if x)
    if head is None:
        raise ValueError("describe() needs a stream or at least one chunk")
    groups = {g.number: g.name for g in spec.fap_groups()}
    active = []
    for col in np.flatnonzero(count[2:]) + 2:
        f = spec.fap(int(col) + 1)
        active.append({
            "fap": f.id, "name": f.name, "units": f.units, "group": f.group, "group_name": groups[f.group],
            "frames": int(count[col]), "min": float(vmin[col]), "max": float(vmax[col]),
        })
    if first is not None and last is not None:
        duration, gaps = float((last + 1) / head.fps), int((last - first + 1) - T)
    else:
        duration, gaps = 0.0, 0
    return {
        "source": head.source,
        "version": head.version,
        "name": head.name,
        "fps": float(head.fps),
        "frames": T,
        "first_frame": first,
        "last_frame": last,
        "duration": duration,
        "gaps": gaps,
        "active_faps": active,
        "fap1_frames": fap1,
        "fap2_frames": fap2,
        "visemes_used": [{"number": n, "label": spec.viseme(n).label} for n in sorted(vis_used)],
        "expressions_used": [{"number": n, "name": spec.expression(n).name} for n in sorted(exp_used)],
        "warnings": warnings,
    }


def describe_text(d: dict) -> str:
    """The human-readable form of a :func:`describe` dict (several lines, no trailing newline)."""
    out = [
        f"FAP stream {d['source']}",
        f"  version   {d['version']}",
        f"  name      {d['name']}",
        f"  fps       {fmt_num(d['fps'])}",
        f"  frames    {d['frames']}" + (
            f" (frame numbers {d['first_frame']}..{d['last_frame']}"
            + (f", {d['gaps']} skipped" if d["gaps"] else "") + ")" if d["frames"] else ""),
        f"  duration  {d['duration']:.3f} s",
    ]
    if d["fap1_frames"]:
        used = ", ".join(f"{v['number']} {v['label']}" for v in d["visemes_used"]) or "none"
        out.append(f"  FAP 1     {d['fap1_frames']} frames; visemes used: {used}")
    if d["fap2_frames"]:
        used = ", ".join(f"{e['number']} {e['name']}" for e in d["expressions_used"]) or "none"
        out.append(f"  FAP 2     {d['fap2_frames']} frames; expressions used: {used}")
    act = d["active_faps"]
    out.append(f"  active low-level FAPs: {len(act)}")
    if act:
        w = max(len(a["name"]) for a in act)
        out.append(f"    {'FAP':>3}  {'name'.ljust(w)}  {'units':5}  {'group':<26}  {'frames':>6}  "
                   f"{'min':>8}  {'max':>8}")
        for a in act:
            grp = f"{a['group']} {a['group_name']}"
            out.append(f"    {a['fap']:>3}  {a['name'].ljust(w)}  {a['units']:5}  {grp:<26}  {a['frames']:>6}  "
                       f"{fmt_num(a['min']):>8}  {fmt_num(a['max']):>8}")
    if d["warnings"]:
        out.append(f"  warnings: {len(d['warnings'])}")
        out.extend(f"    {w}" for w in d["warnings"])
    return "\n".join(out)
