"""``mpeg4fa bench``: what the decoder runs on this machine and why (issue 20).

``--quick`` prints the backend choice of ``backend="auto"`` (the calibration: cached, or measured now in a few
hundred milliseconds) with the CPU it holds for and the time of every candidate; without it the command also
decodes a stream of ``--frames`` frames on the default model (or ``-m``) with each backend and prints the times.
``--recalibrate`` measures again (and replaces the cached choice).
"""

from __future__ import annotations

import time
from typing import Any

import click

from ._common import echo_json, json_option, model_option, quiet_option


def _fmt_bytes(n: int) -> str:
    return f"{n // 1024 ** 2} MiB" if n >= 1024 ** 2 else f"{n // 1024} KiB"


def _describe(cal: dict) -> list[str]:
    cpu = cal.get("cpu") or {}
    caches = cpu.get("caches") or {}
    lines = [f"CPU: {cpu.get('model', '?')}; SIMD: {' '.join(cpu.get('flags') or []) or '-'}; caches: "
             + ", ".join(f"{k} {_fmt_bytes(v)}" for k, v in caches.items()) + f"; {cpu.get('cpus', '?')} threads"]
    chosen = cal["backend"] + (f" ({cal['variant']}{', streaming stores' if cal.get('stream') else ''})"
                               if cal["backend"] == "kernel" else "")
    lines.append(f"backend=\"auto\" runs: {chosen}")
    lines.append(f"why: {cal['reason']}")
    if cal.get("times_ms"):
        p = cal.get("problem", {})
        lines.append(f"measured {cal.get('measured')} on {p.get('vertices')} vertices x {p.get('targets')} targets "
                     f"x {p.get('frames')} frames (best of {cal.get('repeat')}; the winner's repeats spread "
                     f"{100 * float(cal.get('noise', 0)):.1f} %; {cal.get('seconds')} s):")
        for name, ms in sorted(cal["times_ms"].items(), key=lambda kv: kv[1]):
            lines.append(f"  {name:24s} {ms:8.2f} ms")
    return lines


@click.command()
@click.option("--quick", is_flag=True, help="Only the backend choice (the calibration) and why.")
@click.option("--recalibrate", is_flag=True, help="Measure the backend choice again (replaces the cached one).")
@model_option(help="Face model to decode (default: the embedded default face).")
@click.option("--frames", type=click.IntRange(16), default=2000, show_default=True,
              help="Frames of the timed decode (without --quick).")
@json_option
@quiet_option
def bench(quick: bool, recalibrate: bool, model_path: str | None, frames: int, as_json: bool, quiet: bool) -> None:
    """Show which batch backend `backend="auto"` runs here, and why (measured, cached per CPU and version)."""
    from ..animate import calibrate

    if recalibrate:
        calibrate.forget()
    cal = calibrate.calibrate(force=recalibrate)
    out: dict[str, Any] = {"calibration": cal, "cache": str(calibrate.cache_path())}
    if not quick:
        import numpy as np

        from .. import decode
        from ..animate import kernel
        from ..fap.stream import FapStream
        from ..model import load_model

        model = load_model(model_path)
        rng = np.random.default_rng(20)
        st = FapStream.empty(frames, 25.0)
        for f in range(3, 69):
            st.set_fap(f, rng.uniform(-300, 300, frames).round())
        runs = {}
        for b in ["numpy"] + (["kernel"] if kernel.available() else []) + ["auto"]:
            decode(model, FapStream.empty(2), backend=b, range_check="lenient")
            best = float("inf")
            for _ in range(3):
                t0 = time.perf_counter()
                decode(model, st, backend=b, range_check="lenient", exact=False)
                best = min(best, time.perf_counter() - t0)
            runs[b] = round(best * 1e3, 2)
        out["decode_ms"] = runs
        out["decode"] = {"model": model.source, "frames": frames,
                         "points": sum(model.coords[m.coord].neutral.shape[0] for m in model.meshes)}
    if as_json:
        echo_json(out)
        return
    lines = _describe(cal)
    if quiet:                   # -q: only what auto runs
        click.echo(lines[1])
        return
    for line in lines:
        click.echo(line)
    click.echo(f"cached in: {out['cache']} (mpeg4fa bench --quick --recalibrate measures again)")
    if not quick:
        d = out["decode"]
        click.echo(f"decode of {d['frames']} frames x {d['points']} points ({d['model']}), best of 3:")
        for b, ms in out["decode_ms"].items():
            click.echo(f"  {b:8s} {ms:9.1f} ms")
