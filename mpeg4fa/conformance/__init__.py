"""The conformance suite as shipped: the runner (:mod:`.runner`) and the cases it runs, package data
``mpeg4fa.conformance.cases`` (the checkout's ``conformance/cases/``; setup.py maps it).  The generator that
writes the cases (the checkout's ``conformance/*.py``, ``make conformance-regen``) is not part of the wheel.

>>> from mpeg4fa.conformance import find_cases, run_case
>>> results = [run_case(c) for c in find_cases(select=r"^d01_")]
"""

from __future__ import annotations

from .runner import (MPEG4FA_CLI, OPTION_FLAGS, CaseResult, ConformanceCase, animation_arrays, compare,
                     decode_external, decode_in_process, default_root, external_command, find_cases, load_case,
                     load_npz, options_to_cli, run_case, run_suite, totals)

__all__ = [
    "MPEG4FA_CLI", "OPTION_FLAGS", "CaseResult", "ConformanceCase", "animation_arrays", "compare",
    "decode_external", "decode_in_process", "default_root", "external_command", "find_cases", "load_case",
    "load_npz", "options_to_cli", "run_case", "run_suite", "totals",
]
