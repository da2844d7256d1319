"""The conformance runner: load the cases (``conformance/cases`` of the checkout, shipped as the package data
``mpeg4fa.conformance.cases``) and check a decoder against them.

A case folder holds ``case.toml`` (what it tests, options, tolerance), ``scene.wrl`` or ``scene.bt``, usually
``stream.fap``, and either ``expected.npz`` (positive case) or ``expected_error.toml`` (negative case).

Decoders:

* in-process mpeg4fa (default): scene → :class:`mpeg4fa.model.FaceModel` → :func:`mpeg4fa.decode`, each
  case option passed to whichever of these functions takes a parameter of that name;
* an external command (``decoder="mydec {scene} {stream} {out} {options}"``): placeholders are replaced by the
  case's file paths, the output path (an NPZ file the decoder must write) and the case options as CLI flags
  (:func:`options_to_cli`).  A negative case passes when the command exits non-zero, writes no output and
  prints ``<file>:<line>:<col>`` of the expected position on stdout or stderr.

NPZ layout compared: ``frame`` (T,) int64 (exact), ``time`` (T,) float64 seconds (1e-9 s), and for every mesh
instance k in document order ``points_kkk`` (T, N, 3) (max |Δ| ≤ the case tolerance, model units) and
``faces_kkk`` (F, 3) int32 (exact).  ``mesh_names`` is not compared (naming is not normative).

The library is quiet: results are returned as :class:`CaseResult` objects; the CLI prints them.
"""

from __future__ import annotations

import inspect
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
import tomllib
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import options as _options

#: CLI flag of each decoder option (from the one table, :data:`mpeg4fa.options.OPTIONS`).
OPTION_FLAGS: dict[str, str] = {o.name: o.cli for o in _options.OPTIONS.values()}

#: The default external command: mpeg4fa's own CLI.
MPEG4FA_CLI = "{python} -m mpeg4fa decode {stream} --model {scene} -o {out} --no-progress --quiet {options}"


@dataclass
class ConformanceCase:
    """One case folder, as read from its ``case.toml``."""

    name: str
    path: Path
    clause: str
    title: str
    kind: str                       # "positive" | "negative"
    scene: Path
    stream: Path | None
    options: dict[str, Any]
    tolerance: float = 1e-4
    covers: list[str] = field(default_factory=list)
    expected_error: dict[str, Any] | None = None

    @property
    def expected(self) -> Path:
        return self.path / "expected.npz"


@dataclass
class CaseResult:
    """Outcome of one case.  status: "pass" | "fail" (wrong output or wrong error) | "error" (the decoder
    failed on a positive case, or crashed).  max_error: largest |Δ| of the points (model units), if compared."""

    name: str
    clause: str
    title: str
    kind: str
    status: str
    max_error: float | None = None
    message: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "pass"

    def as_dict(self) -> dict[str, Any]:
        return {"case": self.name, "clause": self.clause, "title": self.title, "kind": self.kind,
                "result": self.status, "max_error": self.max_error, "message": self.message,
                "seconds": round(self.seconds, 4)}


# ----------------------------------------------------------------------------------------------- loading

def default_root() -> Path:
    """The suite's cases: the installed package data ``mpeg4fa.conformance.cases``, or ``conformance/cases`` of a checkout."""
    from .._data import data_path

    return data_path("conformance")


def load_case(path: Path) -> ConformanceCase:
    """Read one case folder."""
    from ..errors import ValidationError

    toml_path = path / "case.toml"
    try:
        meta = tomllib.loads(toml_path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ValidationError(f"cannot read {toml_path}: {exc}", source=str(toml_path)) from None
    kind = meta.get("kind", "positive")
    stream = meta.get("stream")
    err = None
    if kind == "negative":
        ep = path / meta.get("expected_error", "expected_error.toml")
        try:
            err = tomllib.loads(ep.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ValidationError(f"cannot read {ep}: {exc}", source=str(ep)) from None
    return ConformanceCase(
        name=meta.get("name", path.name), path=path, clause=meta.get("clause", ""), title=meta.get("title", ""),
        kind=kind, scene=path / meta.get("scene", "scene.wrl"), stream=(path / stream) if stream else None,
        options=dict(meta.get("options", {})), tolerance=float(meta.get("tolerance", 1e-4)),
        covers=list(meta.get("covers", [])), expected_error=err)


def find_cases(root: Path | str | None = None, select: str | None = None) -> list[ConformanceCase]:
    """All case folders under ``root`` (sorted by name); ``select``: a regular expression on the name."""
    from ..errors import ValidationError

    base = Path(root) if root is not None else default_root()
    if (base / "cases").is_dir():
        base = base / "cases"
    if not base.is_dir():
        raise ValidationError(f"conformance folder {base} does not exist", source=str(base))
    if (base / "case.toml").is_file():
        dirs = [base]
    else:
        dirs = sorted(p for p in base.iterdir() if (p / "case.toml").is_file())
    cases = [load_case(d) for d in dirs]
    if select:
        rx = re.compile(select)
        cases = [c for c in cases if rx.search(c.name)]
    return cases


# ----------------------------------------------------------------------------------------------- comparing

def load_npz(path: Path | str) -> dict[str, np.ndarray]:
    """Read an NPZ in the decoder layout (no pickles)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def compare(expected: Mapping[str, np.ndarray], actual: Mapping[str, Any],
            tol: float) -> tuple[bool, float | None, str]:
    """Compare two NPZ-layout mappings.  Returns (ok, max point error, message)."""
    for key in ("frame", "time"):
        if key not in actual:
            return False, None, f"output has no '{key}' array"
    f_e, f_a = np.asarray(expected["frame"]), np.asarray(actual["frame"])
    if f_e.shape != f_a.shape or not np.array_equal(f_e, f_a):
        return False, None, f"frame numbers differ: expected {_short(f_e)}, got {_short(f_a)}"
    t_e, t_a = np.asarray(expected["time"], np.float64), np.asarray(actual["time"], np.float64)
    if t_e.shape != t_a.shape or not np.allclose(t_e, t_a, rtol=0, atol=1e-9):
        return False, None, f"times differ: expected {_short(t_e)}, got {_short(t_a)}"
    n_e = sorted(k for k in expected if k.startswith("points_"))
    n_a = sorted(k for k in actual if k.startswith("points_"))
    if n_e != n_a:
        return False, None, f"expected {len(n_e)} mesh instances, got {len(n_a)}"
    worst = 0.0
    where = ""
    for key in n_e:
        pe = np.asarray(expected[key], np.float64)
        pa = np.asarray(actual[key], np.float64)
        if pe.shape != pa.shape:
            return False, None, f"{key}: shape {pa.shape}, expected {pe.shape}"
        if not np.all(np.isfinite(pa)):
            return False, None, f"{key}: non-finite points"
        if pe.size:
            d = np.abs(pe - pa)
            i = int(np.argmax(d))
            if d.flat[i] > worst:
                worst = float(d.flat[i])
                t, v, c = np.unravel_index(i, pe.shape)
                where = (f"{key} frame index {t} vertex {v} axis {'xyz'[c]}: expected {pe[t, v, c]:.9g}, "
                         f"got {pa[t, v, c]:.9g}")
        fk = "faces_" + key[len("points_"):]
        fe = np.asarray(expected.get(fk, np.zeros((0, 3), np.int32)))
        fa = np.asarray(actual.get(fk, np.zeros((0, 3), np.int32)))
        if fe.shape != fa.shape or not np.array_equal(fe, fa):
            return False, worst, f"{fk}: triangles differ (expected {fe.shape[0]}, got {fa.shape[0]})"
    if worst > tol:
        return False, worst, f"max error {worst:.3g} > tolerance {tol:g} at {where}"
    return True, worst, ""


def _short(a: np.ndarray) -> str:
    s = np.array2string(np.asarray(a)[:8], precision=6, separator=" ")
    return s + (f" … ({a.shape[0]} items)" if a.shape and a.shape[0] > 8 else "")


# ----------------------------------------------------------------------------------------------- decoders

def animation_arrays(anim: Any) -> dict[str, np.ndarray]:
    """An :class:`mpeg4fa.animate.Animation` in the NPZ layout."""
    out: dict[str, np.ndarray] = {
        "frame": np.asarray(anim.frame_numbers, np.int64),
        "time": np.asarray(anim.times, np.float64),
        "mesh_names": np.array([m.name for m in anim.meshes], dtype=str),
    }
    for k, m in enumerate(anim.meshes):
        out[f"points_{k:03d}"] = np.asarray(m.points, np.float32)
        out[f"faces_{k:03d}"] = np.asarray(m.faces, np.int32).reshape(-1, 3)
    return out


def _accepts(fn: Callable, name: str) -> bool:
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):  # pragma: no cover
        return False
    return name in params and params[name].kind in (inspect.Parameter.KEYWORD_ONLY,
                                                      inspect.Parameter.POSITIONAL_OR_KEYWORD)


def _has_var_kw(fn: Callable) -> bool:
    try:
        return any(p.kind == inspect.Parameter.VAR_KEYWORD for p in inspect.signature(fn).parameters.values())
    except (TypeError, ValueError):  # pragma: no cover
        return False


def decode_in_process(scene: Path, stream: Path | None, options: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Decode with mpeg4fa's Python API: ``scene.load`` → ``FaceModel.from_scene`` → ``read_fap`` →
    ``decode``.  Each option goes to every stage that has a parameter of that name (the rest to ``decode``)."""
    from .. import decode as api_decode
    from ..fba.streams import read_stream as read_fap   # .fap or FBA bitstream (by its start code)
    from ..model import FaceModel
    from ..scene import load as load_scene

    stages: list[Callable] = [load_scene, FaceModel.from_scene, read_fap, api_decode]
    kw: list[dict[str, Any]] = [{} for _ in stages]
    for name, value in options.items():
        if name == "fapu" and isinstance(value, Mapping):
            value = {k: float(v) for k, v in value.items()}
        if name == "scene_format":       # scene.load calls it ``format``
            kw[0]["format"] = value
            continue
        placed = False
        for i, fn in enumerate(stages):
            if i == 2 and stream is None:
                continue
            if _accepts(fn, name):
                kw[i][name] = value
                placed = True
        if not placed:
            kw[3][name] = value
    sc = load_scene(str(scene), **kw[0])
    model = FaceModel.from_scene(sc, **kw[1])
    fs = read_fap(str(stream), **kw[2]) if stream is not None else None
    anim = api_decode(model, fs, **kw[3])
    return animation_arrays(anim)


def options_to_cli(options: Mapping[str, Any]) -> list[str]:
    """Case options as CLI flags: ``--beyond clamp``, ``--fapu ES0=69,IRISD0=16,...``, ``--strict-bifs``
    (True; False is left out), ``--mirror on|off|lr|io`` (mpeg4fa decode's spelling): :func:`mpeg4fa.options.to_cli`."""
    return _options.to_cli(options)


def external_command(template: str, scene: Path, stream: Path | None, out: Path,
                     options: Mapping[str, Any]) -> list[str]:
    """Expand ``{scene}``, ``{stream}``, ``{out}``, ``{options}`` and ``{python}`` (this interpreter) in a
    command template (shell words).
    A word that is exactly ``{stream}`` is dropped for a scene-only case; ``{options}`` expands to
    :func:`options_to_cli`; options are appended at the end when the template has no ``{options}``."""
    words = shlex.split(template)
    argv: list[str] = []
    had_options = False
    for w in words:
        if w == "{options}":
            argv += options_to_cli(options)
            had_options = True
            continue
        if w == "{stream}" and stream is None:
            continue
        w = w.replace("{scene}", str(scene)).replace("{out}", str(out)).replace("{python}", sys.executable)
        w = w.replace("{stream}", str(stream) if stream is not None else "")
        argv.append(w)
    if not had_options:
        argv += options_to_cli(options)
    return argv


def decode_external(template: str, case: ConformanceCase, workdir: Path,
                    timeout: float = 120.0) -> tuple[int, str, Path]:
    """Run an external decoder for ``case``: (exit status, stdout + stderr, output path)."""
    out = workdir / "out.npz"
    argv = external_command(template, case.scene, case.stream, out, case.options)
    try:
        proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, errors="replace")
    except FileNotFoundError:
        return 127, f"decoder command not found: {argv[0]}", out
    except subprocess.TimeoutExpired:
        return 124, f"decoder timed out after {timeout:g} s", out
    return proc.returncode, (proc.stdout or "") + (proc.stderr or ""), out


# ----------------------------------------------------------------------------------------------- running

def _check_error(exc: BaseException, want: Mapping[str, Any]) -> str:
    """Empty string when ``exc`` matches the expected error, else what differs."""
    cls = str(want.get("error", "Mpeg4faError"))
    names = [k.__name__ for k in type(exc).__mro__]
    problems = []
    if cls not in names:
        problems.append(f"raised {type(exc).__name__}, expected {cls}")
    source = getattr(exc, "source", None) or ""
    if want.get("file") and source and os.path.basename(str(source)) != want["file"]:
        problems.append(f"in {os.path.basename(str(source))}, expected {want['file']}")
    line, col = getattr(exc, "lineno", None), getattr(exc, "colno", None)
    if "line" in want and (line, col) != (want["line"], want.get("column", col)):
        problems.append(f"at {line}:{col}, expected {want['line']}:{want.get('column')}")
    if "byte_offset" in want and getattr(exc, "byte_offset", None) != want["byte_offset"]:
        problems.append(f"at byte {getattr(exc, 'byte_offset', None)}, expected byte {want['byte_offset']}")
    text = str(exc)
    if want.get("contains") and str(want["contains"]).lower() not in text.lower():
        problems.append(f"message lacks {want['contains']!r}")
    if problems:
        return "; ".join(problems) + f" — {text.splitlines()[0] if text else type(exc).__name__}"
    return ""


def run_case(case: ConformanceCase, decoder: str | None = None,
             override: Mapping[str, Any] | None = None, timeout: float = 120.0) -> CaseResult:
    """Run one case with mpeg4fa in-process (``decoder`` None) or an external command template.

    override: options merged over the case's own (used to test that a wrongly configured decoder fails).
    """
    from ..errors import Mpeg4faError

    t0 = time.perf_counter()
    res = CaseResult(case.name, case.clause, case.title, case.kind, "error")
    opts = dict(case.options)
    opts.update(override or {})
    case_run = ConformanceCase(**{**case.__dict__, "options": opts})
    try:
        if decoder is None:
            try:
                actual = decode_in_process(case.scene, case.stream, opts)
                exc = None
            except Mpeg4faError as e:
                actual, exc = None, e
            if case.kind == "negative":
                if exc is None:
                    res.status, res.message = "fail", "decoded without error; expected " + \
                        str((case.expected_error or {}).get("error"))
                else:
                    msg = _check_error(exc, case.expected_error or {})
                    res.status, res.message = ("fail", msg) if msg else ("pass", "")
            elif exc is not None:
                res.status, res.message = "error", str(exc).splitlines()[0]
            else:
                ok, worst, msg = compare(load_npz(case.expected), actual or {}, case.tolerance)
                res.status, res.max_error, res.message = ("pass" if ok else "fail"), worst, msg
        else:
            with tempfile.TemporaryDirectory(prefix="mpeg4fa-conf-") as tmp:
                rc, text, out = decode_external(decoder, case_run, Path(tmp), timeout)
                _external_result(res, case, rc, text, out)
    except Exception as exc:  # a crash of the decoder under test is a result, not a runner failure
        res.status = "error"
        res.message = f"{type(exc).__name__}: {exc}".splitlines()[0]
        res.message += " | " + traceback.format_exc(limit=-1).strip().splitlines()[-1]
    res.seconds = time.perf_counter() - t0
    return res


def _external_result(res: CaseResult, case: ConformanceCase, rc: int, text: str, out: Path) -> None:
    if case.kind == "negative":
        want = case.expected_error or {}
        if rc == 0:
            res.status, res.message = "fail", "exit status 0; expected an error"
        elif out.exists():
            res.status, res.message = "fail", "an output file was written although decoding failed"
        elif "line" in want or "byte_offset" in want:   # file:LINE:COL, or file:@OFFSET for binary inputs
            if "line" in want:
                where, shown = f":{want['line']}:{want.get('column', '')}", f":{want['line']}:{want.get('column')}"
            else:
                where = shown = f":@{want['byte_offset']}"
            if re.search(re.escape(str(want.get("file", ""))) + re.escape(where) + r"(\D|$)", text):
                res.status = "pass"
            else:
                first = next((ln for ln in text.splitlines() if ln.strip()), "")
                res.status, res.message = "fail", f"no '{want.get('file')}{shown}' in the output: {first[:160]}"
        else:
            res.status = "pass"
        return
    if rc != 0:
        first = next((ln for ln in text.splitlines() if ln.strip()), "")
        res.status, res.message = "error", f"exit status {rc}: {first[:200]}"
        return
    if not out.is_file():
        res.status, res.message = "error", "the decoder wrote no output file"
        return
    ok, worst, msg = compare(load_npz(case.expected), load_npz(out), case.tolerance)
    res.status, res.max_error, res.message = ("pass" if ok else "fail"), worst, msg


def run_suite(root: Path | str | None = None, decoder: str | None = None, select: str | None = None,
              override: Mapping[str, Any] | None = None,
              on_result: Callable[[CaseResult], None] | None = None, timeout: float = 120.0) -> list[CaseResult]:
    """Run every case (``select``: regular expression on names); ``on_result`` is called after each;
    ``timeout``: seconds per case for an external decoder."""
    results = []
    for case in find_cases(root, select):
        r = run_case(case, decoder, override, timeout)
        results.append(r)
        if on_result is not None:
            on_result(r)
    return results


def totals(results: Iterable[CaseResult]) -> dict[str, int]:
    """Counts by status plus ``total``."""
    out = {"total": 0, "pass": 0, "fail": 0, "error": 0}
    for r in results:
        out["total"] += 1
        out[r.status] = out.get(r.status, 0) + 1
    return out


__all__ = ["ConformanceCase", "CaseResult", "find_cases", "load_case", "run_case", "run_suite", "compare",
           "totals", "options_to_cli", "external_command", "animation_arrays", "decode_in_process",
           "default_root", "load_npz", "OPTION_FLAGS", "MPEG4FA_CLI"]
