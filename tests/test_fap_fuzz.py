"""Short fuzz runs of the .fap reader: it never raises anything but Mpeg4faError subclasses, and its
vectorised path agrees exactly with the reference path (streams, warnings, error positions).  The long run
is benchmarks/fuzz_fap.py."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mpeg4fa.testing.fuzz_fap import check, run

from test_fap_read import mask_line


def test_mutation_fuzz_short_run():
    tried, crashes = run(n=1500, seed=12345)
    assert tried == 1500
    assert crashes == [], crashes[0]


_ALPHABET = st.sampled_from(list("0123456789 \t\n\r.-+eE#") + ["nan", "inf", "\u00e9", "\x00", "1 ", "0 "])


@settings(max_examples=300, deadline=None)
@given(st.lists(_ALPHABET, max_size=80).map("".join))
def test_arbitrary_text_after_a_header(body):
    assert check("2.1 fuzz 25 3\n" + body) is None


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.lists(st.integers(3, 68), max_size=6, unique=True),
                          st.lists(st.sampled_from(["0", "-1", "12", "4321", "7441", "1.5", "1e-3", "x", "nan",
                                                    "", "9" * 17, "-0", ".5"]), max_size=8)),
                max_size=5),
       st.sampled_from(["default", "strict", "lenient"]), st.booleans())
def test_structured_records(records, range_check, lenient):
    lines = ["2.1 fuzz 25 1"]
    for i, (faps, vals) in enumerate(records):
        lines.append(mask_line(*faps))
        lines.append(" ".join([str(i)] + vals))
    assert check("\n".join(lines) + "\n", range_check=range_check, lenient=lenient) is None


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes(data):
    assert check(data) is None
