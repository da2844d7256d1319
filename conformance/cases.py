"""All conformance cases, in a stable order (D1 … D18, FAP groups, dialects, long streams, negative cases)."""

from __future__ import annotations

from .build import Case, ErrCase


def all_cases() -> list[Case | ErrCase]:
    """Every case; names are unique and become the folder names under ``conformance/cases``."""
    from . import cases_bifs, cases_core, cases_err, cases_fap, cases_fba, cases_more

    return [*cases_core.CASES, *cases_more.CASES, *cases_fap.CASES, *cases_err.CASES, *cases_bifs.CASES,
            *cases_fba.CASES]
