"""Deliberately broken decoders must fail the cases written to catch them (and pass the others they don't
touch).  Breakage is injected in two ways: in-process, by forcing a wrong option over every case (the decoder
then misreads displacements, ignores the FAPU, ...); externally, with a wrapper script around `mpeg4fa decode`
that forces a wrong flag or corrupts the output."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from mpeg4fa import conformance as conform

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "conformance"


def _failed(override, select):
    res = conform.run_suite(SUITE, select=select, override=override)
    assert res, select
    return {r.name for r in res if not r.ok}, {r.name for r in res}


# (forced options, cases that must fail, cases that must still pass, selection)
BREAKS = [
    ({"displacement_order": "interval"},                            # displacements read interval-major (D2)
     {"d02_vertex_major", "d03_border_continuity"},
     {"d02_empty_entry", "d03_worked_extrapolate"},                 # K = 1: both orders read the same vector
     r"^d0[23]_"),
    ({"table_units": "model", "transform_units": "model"},          # FAPU ignored (D1, D3, D4)
     {"d01_fapu_from_fdp", "d01_fapu_option", "d03_worked_extrapolate", "d04_translation", "d04_scale",
      "d09_worked_def_inline", "d12_68_points", "group02_faps_3_18", "group03_faps_19_30"},
     {"d05_viseme_blend", "d05_same_viseme_twice", "d01_no_fapu_needed_model_units"},  # FAP 1/2: no FAPU
     r"^(d01|d03|d04|d05|d09|d12|group0[123])"),
    ({"beyond": "clamp"}, {"d03_worked_extrapolate", "d03_one_sided_extrapolate", "d03_upper_border_zero"},
     {"d03_worked_clamp", "d03_table_units_model"}, r"^d03_"),
    ({"unmasked": "zero"}, {"d06_unmasked_hold", "d06_unmasked_interpolate", "d16_flags_no_effect",
                            "long_stream_3000"}, {"d06_unmasked_zero"}, r"^(d06|d16|long)"),
    ({"mirror": True}, {"d07_mirror_off", "d07_mirror_lr", "d07_mirror_io"}, {"d07_mirror_on"}, r"^d07_"),
    ({"highlevel_amplitude": "unit"}, {"d05_viseme_blend", "d05_expression_blend", "group01_visemes_expressions"},
     {"d05_highlevel_unit", "d05_lowlevel_select_ignored"}, r"^(d05|group01)"),
]


@pytest.mark.parametrize("override,must_fail,must_pass,select", BREAKS, ids=[str(b[0]) for b in BREAKS])
def test_broken_in_process_decoder_is_caught(override, must_fail, must_pass, select):
    failed, ran = _failed(override, select)
    assert must_fail <= ran and must_pass <= ran
    assert must_fail <= failed, f"not caught: {sorted(must_fail - failed)}"
    assert not (must_pass & failed), f"wrongly failed: {sorted(must_pass & failed)}"


WRAPPER = '''
import sys
sys.path.insert(0, ROOT)
import numpy as np
from mpeg4fa.cli import main

mode, argv = sys.argv[1], sys.argv[2:]
extra = {"interval": ["--displacement-order", "interval"], "nofapu": ["--table-units", "model"]}.get(mode, [])
rc = main(["decode", *argv, "--no-progress", "--quiet", *extra])
if rc == 0 and mode in ("winding", "frames"):
    out = argv[argv.index("-o") + 1]
    with np.load(out) as z:
        arrays = {k: z[k] for k in z.files}
    if mode == "winding":        # triangulates with the opposite winding
        arrays["faces_000"] = arrays["faces_000"][:, [0, 2, 1]]
    else:                        # numbers frames by record index (XF's quirk)
        arrays["frame"] = np.arange(arrays["frame"].shape[0])
    np.savez(out, **arrays)
sys.exit(rc)
'''


@pytest.mark.parametrize("mode,must_fail,must_pass,select", [
    ("interval", {"d02_vertex_major"}, {"d02_interval_major", "d03_worked_clamp"},
     r"^(d02_vertex_major|d02_interval_major|d03_worked_clamp)$"),
    ("nofapu", {"d01_fapu_from_fdp", "d03_worked_clamp"}, {"d01_no_fapu_needed_model_units"},
     r"^(d01_fapu_from_fdp|d03_worked_clamp|d01_no_fapu_needed_model_units)$"),
    ("winding", {"d09_worked_def_inline", "d09_group_fan"}, set(), r"^(d09_worked_def_inline|d09_group_fan)$"),
    ("frames", {"d06_unmasked_hold", "long_stream_3000"}, {"d03_worked_clamp"},
     r"^(d06_unmasked_hold|long_stream_3000|d03_worked_clamp)$"),
])
def test_broken_external_decoder_is_caught(tmp_path, mode, must_fail, must_pass, select):
    script = tmp_path / "broken_decoder.py"
    script.write_text(WRAPPER.replace("ROOT", repr(str(ROOT))), encoding="utf-8")
    cmd = f"{{python}} {script} {mode} {{stream}} --model {{scene}} -o {{out}} {{options}}"
    res = conform.run_suite(SUITE, decoder=cmd, select=select)
    failed = {r.name for r in res if not r.ok}
    assert {r.name for r in res} == must_fail | must_pass
    assert failed == must_fail, {r.name: r.message for r in res}


def test_crashing_decoder_is_an_error_not_a_crash(monkeypatch):
    import mpeg4fa.conformance.runner as c

    def boom(*a, **k):
        raise RuntimeError("decoder bug")

    monkeypatch.setattr(c, "decode_in_process", boom)
    r = c.run_case(c.find_cases(SUITE, r"^d03_worked_clamp$")[0])
    assert r.status == "error" and "decoder bug" in r.message
    r = c.run_case(c.find_cases(SUITE, r"^d02_err_displacement_count$")[0])
    assert r.status == "error"
    assert sys.modules["mpeg4fa.conformance.runner"] is c
