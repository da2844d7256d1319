"""Every bad-input class of the .fap reader (D14, D10) raises ParseError at the right line and column,
on both the fast and the reference path, and never anything but an Mpeg4faError."""

from __future__ import annotations

import pytest

from mpeg4fa.errors import Mpeg4faError, ParseError
from mpeg4fa.fap import parse_fap
from mpeg4fa.fap.checks import PACKED_FAP1_MIN

from test_fap_read import fap_text, mask_line

GOOD = [(mask_line(3, 4), "0 100 -20"), (mask_line(3, 4), "1 110 -25")]


def rec(mask: str, values: str) -> str:
    """Header, one good record (lines 2-3), then the record under test (lines 4-5)."""
    return fap_text([GOOD[0], (mask, values)])


# (name, text, line, col, message fragment)
CASES = [
    ("mask token not 0/1", rec(mask_line(3, 4).replace("1", "x", 1), "1 1 2"), 4, 5, "is 'x'; expected 0 or 1"),
    ("mask token 01", rec("01" + mask_line(3, 4)[1:], "1 1 2"), 4, 1, "is '01'"),
    ("mask too short", rec(mask_line(3, 4)[:-2], "1 1 2"), 4, 134, "has 67 tokens; expected 68"),
    ("mask too long", rec(mask_line(3, 4) + " 0 0", "1 1 2"), 4, 139, "has 70 tokens"),
    ("69th mask token 1", rec(mask_line(3, 4, n=69, extra="1"), "1 1 2"), 4, 137, "mask token 69 is '1'"),
    ("too few values", rec(mask_line(3, 4), "1 1"), 5, 4, "has 1 value after the frame number"),
    ("too many values", rec(mask_line(3, 4), "1 1 2 3"), 5, 7, "has 3 values after the frame number"),
    ("fap1 count between layouts", rec(mask_line(1, 3), "1 1 2 3"), 5, 8, "or 2 (FAP 1 as a single"),
    ("unparsable value", rec(mask_line(3, 4), "1 1 2x"), 5, 5, "FAP 4 (lower_t_midlip) value '2x' is not a number"),
    ("comma decimal", rec(mask_line(3, 4), "1 1,5 2"), 5, 3, "value '1,5' is not a number"),
    ("nan value", rec(mask_line(3, 4), "1 nan 2"), 5, 3, "FAP 3 (open_jaw) value 'nan' is not a finite number"),
    ("inf value", rec(mask_line(3, 4), "1 1 -inf"), 5, 5, "value '-inf' is not a finite number"),
    ("overflowing literal", rec(mask_line(3, 4), "1 1 1e999"), 5, 5, "value '1e999' is not a finite number"),
    ("float32 overflow", rec(mask_line(3, 4), "1 1 1e300"), 5, 5, "outside the float32 range"),
    ("frame not a number", rec(mask_line(3, 4), "a 1 2"), 5, 1, "frame number value 'a' is not a number"),
    ("frame negative", rec(mask_line(3, 4), "-1 1 2"), 5, 1, "frame number '-1' is not a non-negative integer"),
    ("frame fractional", rec(mask_line(3, 4), "1.5 1 2"), 5, 1, "frame number '1.5' is not a non-negative"),
    ("frame repeated", rec(mask_line(3, 4), "0 1 2"), 5, 1, "frame number 0 does not increase"),
    ("frame huge", rec(mask_line(3, 4), "99999999999999999999 1 2"), 5, 1, "too large"),
    ("viseme select", rec(mask_line(1), "1 15 0 63 0"), 5, 3, "viseme_select1 = 15 is outside 0..14"),
    ("viseme select2", rec(mask_line(1), "1 1 -1 63 0"), 5, 5, "viseme_select2 = -1 is outside 0..14"),
    ("viseme blend", rec(mask_line(1), "1 1 2 64 0"), 5, 7, "viseme_blend = 64 is outside 0..63"),
    ("viseme def flag", rec(mask_line(1), "1 1 2 3 2"), 5, 9, "viseme_def = 2 is outside 0..1"),
    ("viseme not integer", rec(mask_line(1), "1 1.5 2 3 0"), 5, 3, "viseme_select1 = 1.5 is not an integer"),
    ("expression select", rec(mask_line(2), "1 7 0 0 0 0 0"), 5, 3, "expression_select1 = 7 is outside 0..6"),
    ("expression intensity", rec(mask_line(2), "1 1 0 0 99 0 0"), 5, 9, "expression_intensity2 = 99"),
    ("init_face flag", rec(mask_line(2), "1 1 0 0 0 3 0"), 5, 11, "init_face = 3 is outside 0..1"),
    ("single fap1 select", rec(mask_line(1), "1 20"), 5, 3, "viseme_select1 = 20 is outside 0..14"),
    ("packed fap1", rec(mask_line(1), f"1 {PACKED_FAP1_MIN + 1234}"), 5, 3, "legacy packed Xface FAP 1"),
    ("beyond bitstream limit", rec(mask_line(3, 4), "1 8000 2"), 5, 3, "beyond the bitstream limit ±7440"),
    ("truncated last record", fap_text(GOOD) + mask_line(3) + "\n", 6, 1, "truncated last record"),
    ("odd whitespace is no separator", rec(mask_line(3, 4), "1 1\x0c2 3"), 5, 3, "value '1\\x0c2' is not a number"),
]


@pytest.mark.parametrize("name,text,line,col,fragment", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("slow", [False, True], ids=["fast", "reference"])
def test_bad_input_position(name, text, line, col, fragment, slow):
    with pytest.raises(ParseError) as ei:
        parse_fap(text, "bad.fap", _force_slow=slow)
    e = ei.value
    assert (e.lineno, e.colno) == (line, col), e
    assert fragment in e.msg
    assert str(e).startswith(f"bad.fap:{line}:{col}: ")
    # positions also hold with CRLF line ends and comments shifting the lines
    with pytest.raises(ParseError) as ei2:
        parse_fap("# c\n" + text.replace("\n", "\r\n"), "bad.fap", _force_slow=slow)
    assert (ei2.value.lineno, ei2.value.colno) == (line + 1, col)


def test_lenient_does_not_hide_unrecoverable_errors():
    for name, text, line, col, _ in CASES:
        if name in ("69th mask token 1", "too many values", "truncated last record"):
            s = parse_fap(text, "bad.fap", lenient=True)
            assert s.warnings and any(w.line == line for w in s.warnings)
            continue
        with pytest.raises(ParseError) as ei:
            parse_fap(text, "bad.fap", lenient=True)
        assert (ei.value.lineno, ei.value.colno) == (line, col)


def test_snippet_and_caret():
    e = pytest.raises(ParseError, parse_fap, rec(mask_line(3, 4), "1 1 2x"), "c.fap").value
    lines = str(e).splitlines()
    assert lines[1].strip() == "1 1 2x" and lines[2].index("^") - lines[1].index("1") == 4


def test_error_in_a_later_block_of_a_long_file():
    recs = [(mask_line(3), f"{i} {i % 100}") for i in range(20000)]
    recs[17000] = (mask_line(3), "17000 oops")
    with pytest.raises(ParseError) as ei:
        parse_fap(fap_text(recs), "long.fap")
    assert (ei.value.lineno, ei.value.colno) == (2 + 2 * 17000 + 1, 7)


@pytest.mark.parametrize("data", [b"", b"\xff\xfe\x00", b"2.1", b"\x00\x00\x00\x00", b"2.1 a 25 1\n" + b"1 " * 68,
                                  "2.1 x 25 1\n\u2028\n".encode()])
def test_garbage_raises_only_mpeg4fa_errors(data):
    with pytest.raises(Mpeg4faError):
        parse_fap(data, "g.fap")
