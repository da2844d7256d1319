"""`make test` runs the conformance suite: every case in conformance/cases against mpeg4fa in-process, plus
the runner's comparison logic and the `mpeg4fa conformance` command."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from mpeg4fa import conformance as conform

ROOT = Path(__file__).resolve().parents[1]
CASES = conform.find_cases(ROOT / "conformance" / "cases")


def test_suite_is_not_empty():
    kinds = {c.kind for c in CASES}
    assert len(CASES) >= 100 and kinds == {"positive", "negative"}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case(case):
    r = conform.run_case(case)
    if not r.ok:
        pytest.fail(f"{case.name} [{case.clause}] {case.title}: {r.status}: {r.message}", pytrace=False)


# ------------------------------------------------------------------------------ the runner itself

def _copy_case(tmp_path: Path, name: str) -> Path:
    dst = tmp_path / name
    shutil.copytree(ROOT / "conformance" / "cases" / name, dst)
    return dst


def test_wrong_expected_output_fails(tmp_path):
    d = _copy_case(tmp_path, "d03_worked_extrapolate")
    with np.load(d / "expected.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["points_000"] = arrays["points_000"].copy()
    arrays["points_000"][2, 0, 1] += 0.01
    np.savez(d / "expected.npz", **arrays)
    r = conform.run_case(conform.load_case(d))
    assert r.status == "fail" and r.max_error == pytest.approx(0.01, rel=1e-3)
    assert "frame index 2 vertex 0 axis y" in r.message


def test_wrong_expected_position_fails(tmp_path):
    d = _copy_case(tmp_path, "d02_err_displacement_count")
    text = (d / "expected_error.toml").read_text()
    (d / "expected_error.toml").write_text(text.replace("line = ", "line = 1").replace("column = ", "column = 9"))
    r = conform.run_case(conform.load_case(d))
    assert r.status == "fail" and "expected" in r.message


def test_negative_case_that_decodes_fails(tmp_path):
    d = _copy_case(tmp_path, "d14_err_repeated_frame")
    shutil.copy(ROOT / "conformance" / "cases" / "d03_worked_clamp" / "stream.fap", d / "stream.fap")
    r = conform.run_case(conform.load_case(d))
    assert r.status == "fail" and "without error" in r.message


def test_compare_checks_frames_faces_and_counts():
    exp = {"frame": np.arange(2), "time": np.arange(2) / 25.0, "points_000": np.zeros((2, 3, 3), np.float32),
           "faces_000": np.array([[0, 1, 2]], np.int32)}
    assert conform.compare(exp, dict(exp), 1e-4)[0]
    assert not conform.compare(exp, {**exp, "frame": np.array([0, 2])}, 1e-4)[0]
    assert not conform.compare(exp, {**exp, "time": np.arange(2) / 30.0}, 1e-4)[0]
    assert not conform.compare(exp, {**exp, "faces_000": np.array([[0, 2, 1]], np.int32)}, 1e-4)[0]
    assert not conform.compare(exp, {**exp, "points_001": exp["points_000"]}, 1e-4)[0]
    bad = exp["points_000"].copy()
    bad[1, 2, 0] = np.nan
    assert not conform.compare(exp, {**exp, "points_000": bad}, 1e-4)[0]
    near = exp["points_000"] + np.float32(5e-5)
    ok, worst, _ = conform.compare(exp, {**exp, "points_000": near}, 1e-4)
    assert ok and worst == pytest.approx(5e-5, rel=1e-3)


def test_external_command_expansion(tmp_path):
    argv = conform.external_command("mydec --in {scene} {stream} -o {out}", Path("s.wrl"), None, Path("o.npz"),
                                    {"beyond": "clamp", "mirror": True, "strict_bifs": True,
                                     "fapu": {"ES0": 69, "MNS0": 30.5}})
    assert argv == ["mydec", "--in", "s.wrl", "-o", "o.npz", "--beyond", "clamp", "--mirror", "on",
                    "--strict-bifs", "--fapu", "ES0=69,MNS0=30.5"]
    argv = conform.external_command("d {options} {scene}", Path("a"), Path("b"), Path("c"), {"unmasked": "zero"})
    assert argv == ["d", "--unmasked", "zero", "a"]


def test_external_decoder_mpeg4fa_cli():
    """mpeg4fa's own `decode` command as an external decoder (positive and negative cases, scene-only case)."""
    res = conform.run_suite(ROOT / "conformance", decoder=conform.MPEG4FA_CLI,
                            select=r"^(d03_worked_clamp|d17_fap_node_frame|d07_mirror_on|d14_err_repeated_frame|"
                                   r"d02_err_displacement_count)$")
    assert len(res) == 5
    assert all(r.ok for r in res), [(r.name, r.message) for r in res if not r.ok]


def test_cli_json_and_exit_status(tmp_path, capsys):
    from mpeg4fa.cli import main

    rc = main(["conformance", str(ROOT / "conformance"), "-k", "^d05_", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["totals"]["total"] == out["totals"]["pass"] >= 5
    assert {"case", "clause", "result", "max_error"} <= set(out["cases"][0])
    d = _copy_case(tmp_path, "d05_viseme_blend")
    with np.load(d / "expected.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["points_000"] = arrays["points_000"] + np.float32(1)
    np.savez(d / "expected.npz", **arrays)
    rc = main(["conformance", str(tmp_path)])
    text = capsys.readouterr().out
    assert rc == 1 and "d05_viseme_blend" in text and "fail" in text and "1 case: 0 passed, 1 failed" in text
