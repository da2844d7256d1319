"""Batch reports: ``DIR/report.json``, ``DIR/report.csv`` (one row per item) and ``DIR/report.html`` (the
corpus table, sortable by any column; histograms as inline SVG; per-item findings; links to the rendered
videos), made from every ``DIR/batch-*.jsonl`` manifest, so one page shows what decode, render, quality,
convert and validate found for each file.  Self-contained: no script or style is fetched from anywhere.
"""

from __future__ import annotations

import csv
import html
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from .._io import atomic_open
from .manifest import read_records

#: (figure key, column title, format) shown in the table and the CSV, in order
COLUMNS: list[tuple[str, str, str]] = [
    ("frames", "frames", "d"), ("fps", "fps", "g"), ("duration_s", "duration s", ".2f"),
    ("active_faps", "active FAPs", "d"), ("ranges_exceeded", "ranges exceeded", "d"),
    ("bilabial_share", "bilabial closure", "%"), ("rounded_share", "rounded protrusion", "%"),
    ("labiodental_share", "labiodental tuck", "%"), ("jerk_rms", "jerk rms", ".3g"),
    ("findings_error", "validation errors", "d"), ("findings_warning", "validation warnings", "d"),
    ("warning_count", "warnings", "d"),
]
#: (figure key, title) of the histograms
HISTOGRAMS = [("frames", "frames"), ("duration_s", "duration (s)"), ("active_faps", "active FAPs"),
              ("bilabial_share", "bilabial closure share"), ("seconds", "seconds per item (all tasks)")]


def collect(out_dir: str | os.PathLike) -> dict[str, Any]:
    """Every task's records in ``out_dir`` merged per input file (the same file run by several tasks is one
    row): ``{"tasks": {task: {done, failed}}, "items": [row]}``; a row has ``id``, ``input``, ``states`` {task:
    state}, ``figures`` (merged), ``errors`` {task: line}, ``outputs`` {task: [paths]}, ``warnings`` /
    ``findings`` (lists), ``seconds`` (sum)."""
    rows: dict[str, dict[str, Any]] = {}
    tasks: dict[str, dict[str, int]] = {}
    for mf in sorted(Path(out_dir).glob("batch-*.jsonl")):
        task = mf.stem[len("batch-"):]
        recs = read_records(mf)
        tasks[task] = {"done": 0, "failed": 0}
        for ident, rec in recs.items():
            tasks[task][rec["state"]] = tasks[task].get(rec["state"], 0) + 1
            key = os.path.realpath(rec["input"]) if rec.get("input") else ident
            row = rows.setdefault(key, {"id": ident, "input": rec.get("input"), "states": {}, "figures": {},
                                        "errors": {}, "outputs": {}, "warnings": [], "findings": [],
                                        "seconds": 0.0})
            if len(ident) > len(row["id"]):   # the most telling name (relative to the widest common folder)
                row["id"] = ident
            row["states"][task] = rec["state"]
            row["seconds"] += float(rec.get("seconds") or 0)
            if rec.get("error"):
                row["errors"][task] = rec["error"]
            row["outputs"][task] = [o["path"] for o in rec.get("outputs", [])]
            figs = dict(rec.get("figures") or {})
            for w in figs.pop("warnings", []) or []:
                if w not in row["warnings"]:
                    row["warnings"].append(w)
            row["findings"] += figs.pop("findings", []) or []
            for k, v in figs.items():
                if row["figures"].get(k) is None:
                    row["figures"][k] = v
    return {"tasks": tasks, "items": sorted(rows.values(), key=lambda r: r["id"])}


def _fmt(v: Any, f: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if f == "%":
        return f"{100 * float(v):.0f} %"
    if f == "d":
        return str(int(v))
    return format(float(v), f)


def _video(row: dict[str, Any]) -> str | None:
    for p in row["outputs"].get("render", []):
        if p.lower().endswith((".mp4", ".png")):
            return p
    return None


def write_csv(data: dict[str, Any], path: Path) -> None:
    tasks = sorted(data["tasks"])
    head = ["id", "input"] + [f"{t}_state" for t in tasks] + [k for k, _, _ in COLUMNS] + \
        ["seconds", "video", "error"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for r in data["items"]:
        w.writerow([r["id"], r["input"]] + [r["states"].get(t, "") for t in tasks]
                   + ["" if r["figures"].get(k) is None else r["figures"][k] for k, _, _ in COLUMNS]
                   + [f"{r['seconds']:.3f}", _video(r) or "", " | ".join(r["errors"].values())])
    with atomic_open(path, "w", newline="") as f:
        f.write(buf.getvalue())


def histogram_svg(values: list[float], title: str, bins: int = 12, width: int = 260, height: int = 120) -> str:
    """An inline SVG histogram of ``values`` (bars, axis labels at both ends, the count per bar on hover)."""
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    esc = html.escape(title)
    if not vals:
        return f'<figure class="hist"><figcaption>{esc}</figcaption><p class="none">no values</p></figure>'
    lo, hi = min(vals), max(vals)
    span = hi - lo or 1.0
    n = bins
    if hi == lo:  # one value: one bar in the middle
        lo, hi = lo - 0.5 * (abs(lo) or 1), hi + 0.5 * (abs(hi) or 1)
        span = hi - lo
    counts = [0] * n
    for v in vals:
        counts[min(n - 1, int((v - lo) / span * n))] += 1
    top = max(counts)
    pad_b, pad_t = 18, 16
    bw = (width - 10) / n
    bars = []
    for k, c in enumerate(counts):
        h = (height - pad_b - pad_t) * c / top
        x = 5 + k * bw
        a, b = lo + k * span / n, lo + (k + 1) * span / n
        bars.append(f'<rect x="{x:.1f}" y="{height - pad_b - h:.1f}" width="{max(bw - 2, 1):.1f}" '
                    f'height="{h:.1f}"><title>{a:.4g} – {b:.4g}: {c}</title></rect>')
    lo_v, hi_v = min(vals), max(vals)
    axis = (f'<text x="5" y="{height - 4}" class="ax">min {lo_v:.3g}</text>'
            f'<text x="{width - 5}" y="{height - 4}" class="ax" text-anchor="end">max {hi_v:.3g}</text>'
            f'<text x="{width - 5}" y="10" class="ax" text-anchor="end">tallest bar: {top} files</text>')
    return (f'<figure class="hist"><figcaption>{esc} <span>(n = {len(vals)})</span></figcaption>'
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
            f'viewBox="0 0 {width} {height}">{"".join(bars)}{axis}</svg></figure>')


_CSS = """
body{font:13px/1.4 system-ui,sans-serif;margin:20px;color:#1d2330;background:#fafbfc}
h1{font-size:21px;margin:0 0 4px} .sum{color:#4a5263;margin:0 0 14px}
.hists{display:flex;flex-wrap:wrap;gap:12px;margin-bottom:16px}
.hist{margin:0;background:#fff;border:1px solid #dde1e8;border-radius:6px;padding:8px}
.hist figcaption{font-weight:600;font-size:12px} .hist span{font-weight:400;color:#6b7385}
.hist rect{fill:#4f7bd9} .hist .ax{font-size:10px;fill:#6b7385} .none{color:#999}
table{border-collapse:collapse;background:#fff;border:1px solid #dde1e8;font-size:12px}
th,td{padding:4px 7px;border-bottom:1px solid #eceef2;text-align:right;white-space:nowrap;vertical-align:top}
th{background:#eef1f6;cursor:pointer;user-select:none;position:sticky;top:0;white-space:normal;max-width:78px;
vertical-align:bottom}
th.asc::after{content:" ▲"} th.desc::after{content:" ▼"}
td.l,th.l{text-align:left} th.l{max-width:none} tr.failed td{background:#fff1f0}
.err{color:#b42318;white-space:normal;font-family:ui-monospace,monospace;font-size:11px;max-width:460px}
.b{display:inline-block;border-radius:3px;padding:0 4px;margin-right:3px;font-size:11px}
.b-done{background:#dcf5e3;color:#1a7f37} .b-failed{background:#fde2e0;color:#b42318}
details{text-align:left;white-space:normal;max-width:360px} summary{cursor:pointer;color:#4a5263}
details li{font-family:ui-monospace,monospace;font-size:11px}
"""

_JS = """
document.querySelectorAll('th').forEach(function(th, col){
  th.addEventListener('click', function(){
    var tb = th.closest('table').tBodies[0], rows = Array.prototype.slice.call(tb.rows);
    var asc = !th.classList.contains('asc');
    th.parentNode.querySelectorAll('th').forEach(function(h){h.classList.remove('asc','desc');});
    th.classList.add(asc ? 'asc' : 'desc');
    rows.sort(function(a, b){
      var x = a.cells[col].dataset.v, y = b.cells[col].dataset.v;
      var nx = parseFloat(x), ny = parseFloat(y);
      if (x === '' || x === undefined) return 1; if (y === '' || y === undefined) return -1;
      var c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
      return asc ? c : -c;
    });
    rows.forEach(function(r){ tb.appendChild(r); });
  });
});
"""


def _cell(text: str, value: Any = None, cls: str = "") -> str:
    v = "" if value is None else html.escape(str(value), quote=True)
    c = f' class="{cls}"' if cls else ""
    return f'<td{c} data-v="{v}">{text}</td>'


def render_html(data: dict[str, Any], title: str = "mpeg4fa batch report") -> str:
    """The report page (a complete HTML document)."""
    items = data["items"]
    n_fail = sum(1 for r in items if "failed" in r["states"].values())
    parts = [f"<h1>{html.escape(title)}</h1>",
             f'<p class="sum">{len(items)} files; ' + "; ".join(
                 f"{t}: {c.get('done', 0)} done, {c.get('failed', 0)} failed" for t, c in sorted(data["tasks"].items()))
             + f"; {n_fail} file{'' if n_fail == 1 else 's'} with a failure.</p>", '<div class="hists">']
    for key, label in HISTOGRAMS:
        vals = [r["seconds"] if key == "seconds" else r["figures"].get(key) for r in items]
        if key != "seconds" and all(v is None for v in vals):
            continue
        parts.append(histogram_svg([v for v in vals if v is not None], label))
    parts.append("</div>")
    head = ['<th class="l">file</th>', '<th class="l">tasks</th>'] + \
        [f"<th>{html.escape(t)}</th>" for _, t, _ in COLUMNS] + \
        ['<th>seconds</th>', '<th class="l">video</th>', '<th class="l">findings and warnings</th>']
    parts.append(f'<table id="corpus"><thead><tr>{"".join(head)}</tr></thead><tbody>')
    for r in items:
        failed = "failed" in r["states"].values()
        errs = "".join(f'<div class="err">{html.escape(t)}: {html.escape(e)}</div>' for t, e in r["errors"].items())
        cells = [_cell(html.escape(r["id"]) + errs, r["id"], "l")]
        badges = "".join(f'<span class="b b-{html.escape(st)}">{"✓" if st == "done" else "✗"} {html.escape(t)}</span>'
                         for t, st in sorted(r["states"].items()))
        cells.append(_cell(badges, ",".join(f"{t}:{st}" for t, st in sorted(r["states"].items())), "l"))
        for k, _, f in COLUMNS:
            v = r["figures"].get(k)
            cells.append(_cell(_fmt(v, f), v))
        cells.append(_cell(f"{r['seconds']:.2f}", round(r["seconds"], 4)))
        vid = _video(r)
        if vid:
            href = html.escape(Path(vid).as_posix(), quote=True)
            label = "▶ video" if vid.lower().endswith(".mp4") else "frame"
            cells.append(_cell(f'<a href="{href}">{label}</a>', vid, "l"))
        else:
            cells.append(_cell("", "", "l"))
        extra = r["findings"] + r["warnings"]
        body = ""
        if extra:
            lis = "".join(f"<li>{html.escape(x)}</li>" for x in extra[:50])
            body = f"<details><summary>{len(extra)}</summary><ul>{lis}</ul></details>"
        cells.append(_cell(body, len(extra), "l"))
        parts.append(f'<tr class="{"failed" if failed else "ok"}">{"".join(cells)}</tr>')
    parts.append("</tbody></table>")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{_CSS}</style></head><body>{''.join(parts)}<script>{_JS}</script></body></html>\n")


def write_reports(out_dir: str | os.PathLike) -> dict[str, str]:
    """Write report.json, report.csv and report.html in ``out_dir``; returns their paths by kind."""
    d = Path(out_dir)
    data = collect(d)
    paths = {"json": d / "report.json", "csv": d / "report.csv", "html": d / "report.html"}
    with atomic_open(paths["json"]) as f:
        f.write(json.dumps(data, indent=1, ensure_ascii=False, default=str) + "\n")
    write_csv(data, paths["csv"])
    with atomic_open(paths["html"]) as f:
        f.write(render_html(data))
    return {k: str(v) for k, v in paths.items()}
