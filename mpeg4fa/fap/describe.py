"""Summaries of a :class:`FapStream` for ``mpeg4fa info X.fap``: :func:`describe` (JSON-able dict) and
:func:`describe_text` (the text the CLI prints)."""

from __future__ import annotations

import numpy as np

from .. import spec
from .checks import fmt_num
from .stream import FapStream


def describe(stream: FapStream) -> dict:
    """A JSON-able summary of ``stream``.

    Keys: ``source``, ``version``, ``name``, ``fps``, ``frames`` (number of records), ``first_frame``,
    ``last_frame`` (frame numbers, None when empty), ``duration`` (s, D6: (last frame + 1) / fps),
    ``gaps`` (number of skipped frame numbers), ``active_faps`` (one dict per low-level FAP masked in at
    least one record: ``fap``, ``name``, ``units``, ``group``, ``group_name``, ``frames`` (records where it is
    masked), ``min``, ``max``), ``fap1_frames``, ``fap2_frames``, ``visemes_used`` / ``expressions_used``
    (numbers selected with a select field ≠ 0, with their labels/names), ``warnings`` (strings).
    """
    T = stream.n_frames
    mask = np.asarray(stream.mask, bool)
    vals = np.asarray(stream.values, np.float64)
    fn = np.asarray(stream.frame_numbers, np.int64)
    groups = {g.number: g.name for g in spec.fap_groups()}
    active = []
    for c in np.flatnonzero(mask[:, 2:].any(axis=0)) + 2:
        sel = mask[:, c]
        v = vals[sel, c]
        f = spec.fap(int(c) + 1)
        active.append({
            "fap": f.id, "name": f.name, "units": f.units, "group": f.group, "group_name": groups[f.group],
            "frames": int(sel.sum()), "min": float(v.min()), "max": float(v.max()),
        })
    vis_sel = mask[:, 0]
    exp_sel = mask[:, 1]
    vis = np.asarray(stream.viseme)[vis_sel][:, :2]
    exp = np.asarray(stream.expression)[exp_sel][:, [0, 2]]
    visemes_used = sorted({int(x) for x in vis.ravel() if x})
    expressions_used = sorted({int(x) for x in exp.ravel() if x})
    return {
        "source": stream.source,
        "version": stream.version,
        "name": stream.name,
        "fps": float(stream.fps),
        "frames": T,
        "first_frame": int(fn[0]) if T else None,
        "last_frame": int(fn[-1]) if T else None,
        "duration": stream.duration,
        "gaps": int((fn[-1] - fn[0] + 1) - T) if T else 0,
        "active_faps": active,
        "fap1_frames": int(vis_sel.sum()),
        "fap2_frames": int(exp_sel.sum()),
        "visemes_used": [{"number": n, "label": spec.viseme(n).label} for n in visemes_used],
        "expressions_used": [{"number": n, "name": spec.expression(n).name} for n in expressions_used],
        "warnings": [str(d) for d in stream.warnings],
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
