"""The one source of the documented figures: benchmarks record them, the docs include them (issue 18).

A benchmark calls ``record`` for each figure it prints::

    from _record import record
    record("fba", "decode, C kernel", 2640, "x real time", goal=">= 1000", group="speed", summary=True)

Each call merges the figure into ``benchmarks/results/<bench>.json`` (written atomically): its value, unit, goal
(``"<= 2000"`` style goals are checked and give ``met``), an optional ``detail`` text, the date, the command
line and the machine (CPU model, SIMD flags, cache sizes, logical cores, load average).  Set ``MPEG4FA_RESULTS``
to write elsewhere (a scratch folder for trial runs); ``MPEG4FA_RESULTS=off`` records nothing.

The docs include the records through marked regions, rendered by this file::

    <!-- figures: fba speed -->      (the figures of bench "fba", group "speed"; "fba" alone: all its figures)
    ...generated table...
    <!-- /figures -->

``<!-- figures: summary -->`` renders every figure recorded with ``summary=True`` (docs/performance.md).
``python benchmarks/_record.py`` (``make figures``) rewrites every region of README.md and docs/*.md from the
stored records; ``--check`` exits 1 and names the regions that differ (tests/test_figures.py runs it), so a
number in a marked region is never typed by hand.  Only the standard library is used.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
#: SIMD flags worth naming (from /proc/cpuinfo), in this order.
FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512_vnni", "neon", "asimd")
REGION = re.compile(r"(?P<open><!-- figures: (?P<spec>[^>]*?) -->\n)(?P<body>.*?)(?P<close><!-- /figures -->)", re.S)
GOAL = re.compile(r"^\s*(?P<op><=|>=|<|>|==)\s*(?P<num>[-+0-9.eE_,]+)\s*$")


# ----------------------------------------------------------------------------------------------- the machine
def _cpuinfo() -> dict[str, str]:
    info: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            k, _, v = line.partition(":")
            k = k.strip()
            if k and k not in info:
                info[k] = v.strip()
            if not line.strip() and info:
                break
    except OSError:
        pass
    return info


def cache_sizes() -> dict[str, str]:
    """Cache sizes of CPU 0, e.g. ``{"L1d": "32K", "L1i": "32K", "L2": "512K", "L3": "32768K"}``."""
    out: dict[str, str] = {}
    base = Path("/sys/devices/system/cpu/cpu0/cache")
    for d in sorted(base.glob("index*")):
        try:
            level = (d / "level").read_text().strip()
            kind = (d / "type").read_text().strip()
            size = (d / "size").read_text().strip()
        except OSError:
            continue
        out[f"L{level}" + {"Data": "d", "Instruction": "i"}.get(kind, "")] = size
    return out


def machine() -> dict[str, object]:
    """The machine a figure was measured on: CPU model, SIMD flags, caches, logical cores, load average."""
    import platform

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _machine import cpu_model

    flags = set(_cpuinfo().get("flags", _cpuinfo().get("Features", "")).split())
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = []
    return {"cpu": cpu_model(), "flags": [f for f in FLAGS if f in flags], "caches": cache_sizes(),
            "cores": os.cpu_count(), "load": load, "python": platform.python_version()}


def machine_line(m: dict) -> str:
    """``AMD EPYC (AVX2, FMA; L2 512K, L3 32768K; 2 logical cores)``."""
    caches = m.get("caches") or {}
    parts = [", ".join(f.upper() for f in m.get("flags") or [] if f != "sse4_2") or "no AVX",
             ", ".join(f"{k} {caches[k]}" for k in ("L2", "L3") if k in caches),
             f"{m.get('cores')} logical cores"]
    return f"{m.get('cpu')} ({'; '.join(p for p in parts if p)})"


# ------------------------------------------------------------------------------------------------- recording
def _target(bench: str) -> Path | None:
    where = os.environ.get("MPEG4FA_RESULTS", "")
    if where.lower() in ("off", "0", "no"):
        return None
    return (Path(where) if where else RESULTS) / f"{bench}.json"


def goal_met(value: float, goal: str | None) -> bool | None:
    """Whether ``value`` meets a goal such as ``"<= 2000"`` (None for a goal in words or no goal)."""
    m = GOAL.match(goal or "")
    if not m:
        return None
    g = float(m.group("num").replace(",", "").replace("_", ""))
    return {"<=": value <= g, ">=": value >= g, "<": value < g, ">": value > g, "==": value == g}[m.group("op")]


def record(bench: str, name: str, value: float, unit: str, goal: str | None = None, *, detail: str = "",
           group: str = "", summary: bool = False, fmt: str | None = None) -> dict:
    """Store one figure of benchmark ``bench`` (merged into benchmarks/results/<bench>.json; returns the entry).

    ``name`` labels the row (and is its key: recording it again replaces it); ``value`` in ``unit`` (``"s"``,
    ``"x real time"``, ``"bit/s"``...); ``goal`` a string, ``"<= 2000"`` style (in ``unit``) when it can be
    checked; ``detail`` words shown beside the value; ``group`` selects a table of the bench in the docs;
    ``summary`` puts the figure in docs/performance.md's table; ``fmt`` a format spec for the value (default:
    3 significant digits, thousands separated).
    """
    entry = {"value": float(value), "unit": unit, "goal": goal, "met": goal_met(float(value), goal),
             "detail": detail, "group": group, "summary": bool(summary), "fmt": fmt,
             "date": _dt.date.today().isoformat(),
             "command": " ".join([Path(sys.argv[0]).name] + sys.argv[1:]) if sys.argv and sys.argv[0] else ""}
    path = _target(bench)
    if path is None:
        return entry
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        data = {}
    m = machine()
    machines = data.setdefault("machines", {})
    key = f"{m['cpu']} / {','.join(m['flags'])}"          # the load average changes; the machine does not
    machines[key] = {k: v for k, v in m.items()}
    entry["machine"] = key
    entry["load"] = m["load"][0] if m["load"] else None      # 1-minute load average when it was measured
    data["bench"] = bench
    data.setdefault("figures", {})[name] = entry
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{bench}.", suffix=".json")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)
    return entry


# ------------------------------------------------------------------------------------------------- rendering
def fmt_value(v: float, fmt: str | None = None) -> str:
    """3 significant digits, thousands separated: 2640.3 → ``2,640``, 0.4817 → ``0.482``."""
    if fmt:
        return format(v, fmt)
    if v == 0 or not (abs(v) < 1e15):
        return f"{v:g}"
    if abs(v) >= 100:
        return f"{round(v):,}"
    from math import floor, log10

    digits = max(0, 2 - int(floor(log10(abs(v)))))
    return f"{v:,.{digits}f}"


def _load(results: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text(encoding="utf-8")) for p in sorted(results.glob("*.json"))}


def _rows(items: list[tuple[str, str, dict]], with_bench: bool) -> list[str]:
    head = ("| benchmark " if with_bench else "") + "| figure | result | goal | met |"
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for bench, name, e in items:
        val = f"{fmt_value(e['value'], e.get('fmt'))} {e['unit']}".strip()
        if e.get("detail"):
            val += f" ({e['detail']})"
        met = {True: "yes", False: "**no**", None: ""}[e.get("met")]
        goal = (e.get("goal") or "").replace("<=", "≤").replace(">=", "≥")
        out.append(("| " + bench + " " if with_bench else "") + f"| {name} | {val} | {goal} | {met} |")
    return out


def render(spec: str, records: dict[str, dict]) -> str:
    """The markdown of one region: ``"BENCH [GROUP]"`` or ``"summary"``."""
    words = spec.split()
    if not words:
        raise ValueError("empty figures region")
    if words[0] == "summary":
        items = [(b, n, e) for b, r in records.items() for n, e in r.get("figures", {}).items() if e.get("summary")]
        with_bench = True
    else:
        if words[0] not in records:
            raise ValueError(f"no record benchmarks/results/{words[0]}.json")
        group = " ".join(words[1:])
        items = [(words[0], n, e) for n, e in records[words[0]].get("figures", {}).items()
                 if not group or e.get("group") == group]
        with_bench = False
        if not items:
            raise ValueError(f"no figures of group {group!r} in benchmarks/results/{words[0]}.json")
    # one table per machine, rows in recording order (json keeps the insertion order of each file)
    by_machine: dict[str, list] = {}
    for it in items:
        by_machine.setdefault(it[2].get("machine", "?"), []).append(it)
    out: list[str] = []
    for key, rows in by_machine.items():
        m = next((r["machines"][key] for r in records.values() if key in r.get("machines", {})), {"cpu": key})
        dates = sorted({e["date"] for _, _, e in rows})
        cmds = sorted({e.get("command", "") for b, _, e in rows if e.get("command")} if not with_bench else set())
        when = dates[0] if len(dates) == 1 else f"{dates[0]} – {dates[-1]}"
        loads = sorted(e["load"] for _, _, e in rows if e.get("load") is not None)
        if loads:
            lo, hi = f"{loads[0]:.1f}", f"{loads[-1]:.1f}"
            when += f", load average {lo}" + (f"–{hi}" if hi != lo else "")
        out.append(f"Measured on {machine_line(m)}, {when}" + (f" (`{'`, `'.join(cmds)}`)" if cmds else "") + ":")
        out.append("")
        out.extend(_rows(rows, with_bench))
        out.append("")
    return "\n".join(out)


def pages() -> list[Path]:
    return [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))


def update(check: bool, results: Path = RESULTS, files: list[Path] | None = None) -> list[str]:
    """Rewrite (or, with ``check``, compare) every marked region; returns the regions that differed."""
    records = _load(results)
    stale: list[str] = []
    for page in files if files is not None else pages():
        text = page.read_text(encoding="utf-8")

        def sub(m: re.Match) -> str:
            body = render(m.group("spec"), records) + "\n"
            if body != m.group("body"):
                stale.append(f"{page.relative_to(ROOT) if page.is_relative_to(ROOT) else page}: "
                             f"figures: {m.group('spec')}")
            return m.group("open") + body + m.group("close")

        new = REGION.sub(sub, text)
        if new != text and not check:
            page.write_text(new, encoding="utf-8")
    return stale


def main(argv: list[str]) -> int:
    check = "--check" in argv
    try:
        stale = update(check)
    except ValueError as exc:
        print(f"figures: error: {exc}", file=sys.stderr)
        return 2
    for s in stale:
        print(("stale (run `make figures`): " if check else "updated: ") + s)
    return 1 if (check and stale) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
