"""ASCII .fap reader: the dialects of DECISIONS.md D14 (points 1–11 and the worked example), D6 frame
mapping, D10 ranges, and the real files of ../shared/realdata (expected facts from realdata/README.md)."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa.errors import Diagnostic, ParseError, UnsupportedError
from mpeg4fa.fap import FapStream, iter_fap, parse_fap, read_fap


def mask_line(*faps: int, n: int = 68, extra: str = "0") -> str:
    """A mask line with the given FAP numbers set (``n`` = 69 appends ``extra`` as token 69)."""
    toks = ["0"] * 68
    for f in faps:
        toks[f - 1] = "1"
    if n == 69:
        toks.append(extra)
    return " ".join(toks)


def fap_text(records: list[tuple[str, str]], header: str = "2.1 test 25 {n}") -> str:
    body = "".join(f"{m}\n{v}\n" for m, v in records)
    return header.format(n=len(records)) + "\n" + body


# ------------------------------------------------------------------------------------------ D14.1-2

def test_d14_1_line_endings_tabs_and_bom_give_identical_streams():
    text = fap_text([(mask_line(3, 4), "0 100 -20"), (mask_line(3, 4), "1 110 -25")])
    lf = parse_fap(text)
    crlf = parse_fap(text.replace("\n", "\r\n"))
    cr = parse_fap(text.replace("\n", "\r"))
    tabs = parse_fap(text.replace("0 100 -20", "0\t100\t-20\t"))
    bom = parse_fap(b"\xef\xbb\xbf" + text.encode())
    for s in (crlf, cr, tabs, bom):
        assert s == lf
    assert lf.values[1, 2] == 110 and lf.values[1, 3] == -25


def test_d14_1_latin1_fallback_keeps_the_name():
    data = fap_text([(mask_line(3), "0 1")], header="2.1 caf\xe9 25 {n}").encode("latin-1")
    s = parse_fap(data)
    assert s.name == "caf\u00e9"
    # valid UTF-8 stays UTF-8
    assert parse_fap(data.decode("latin-1").encode("utf-8")).name == "caf\u00e9"


def test_d14_2_comments_and_blank_lines_anywhere_and_line_numbers_count_them():
    text = ("# made by hand\n\n2.1 x 25 2\n  # comment between records\n" + mask_line(3) + "\n\n"
            "   \t\n# between mask and values\n0 100\n" + mask_line(3) + "\n1 nan\n")
    with pytest.raises(ParseError) as ei:
        parse_fap(text, "c.fap")
    assert (ei.value.lineno, ei.value.colno) == (11, 3)
    ok = parse_fap(text.replace("nan", "7"))
    assert ok.n_frames == 2 and list(ok.record_lines) == [9, 11]


# -------------------------------------------------------------------------------------------- D14.3

def test_d14_3_worked_example_name_with_space():
    s = parse_fap(fap_text([(mask_line(3), "0 1")], header="2.1 AU Interpolation_3.fap 25 1"))
    assert (s.version, s.name, s.fps, s.n_frames) == ("2.1", "AU Interpolation_3.fap", 25.0, 1)


def test_d14_3_windows_path_name_and_decimal_fps():
    header = r"2.1 C:\Users\balci\Work\FACE\exml2fap\files\TempFile 29.97 1"
    s = parse_fap(fap_text([(mask_line(3), "0 1")], header=header))
    assert s.name == r"C:\Users\balci\Work\FACE\exml2fap\files\TempFile"
    assert s.fps == 29.97
    assert s.times[0] == 0.0


@pytest.mark.parametrize("header,col,needle", [
    ("2.1 x 25", 9, "expected at least 4"),
    ("2.1 x 0 1", 7, "frame_rate '0'"),
    ("2.1 x -25 1", 7, "frame_rate '-25'"),
    ("2.1 x nan 1", 7, "frame_rate 'nan'"),
    ("2.1 x 1e999 1", 7, "frame_rate '1e999'"),
    ("2.1 x 25 -1", 10, "number_of_frames '-1'"),
    ("2.1 x 25 1.5", 10, "number_of_frames '1.5'"),
])
def test_d14_3_bad_headers_are_positioned(header, col, needle):
    with pytest.raises(ParseError) as ei:
        parse_fap(header + "\n", "h.fap")
    assert (ei.value.lineno, ei.value.colno) == (1, col)
    assert needle in ei.value.msg


def test_d14_3_no_header():
    with pytest.raises(ParseError) as ei:
        parse_fap("# only a comment\n\n", "e.fap")
    assert ei.value.location() == "e.fap:1:1"
    assert "no header" in ei.value.msg


# -------------------------------------------------------------------------------------------- D14.4

@pytest.mark.parametrize("version", ["2.0", "2.1", "2.2"])
def test_d14_4_versions_read_alike(version):
    s = parse_fap(fap_text([(mask_line(3), "0 200")], header=version + " x 25 1"))
    assert s.version == version and s.values[0, 2] == 200 and s.warnings == []


def test_d14_4_v20_divisor_worked_example():
    text = fap_text([(mask_line(1, 3), "0 1 2 40 0 200")], header="2.0 vreng 25 1")
    assert parse_fap(text).values[0, 2] == 200
    s = parse_fap(text, v20_divisor=20)
    assert s.values[0, 2] == 10
    assert list(s.viseme[0]) == [1, 2, 40, 0]          # FAP 1 is not scaled
    assert parse_fap(text.replace("2.0", "2.1", 1), v20_divisor=20).values[0, 2] == 200


@pytest.mark.parametrize("version", ["3.1", "3.2"])
def test_d14_4_bap_files_are_refused(version):
    with pytest.raises(UnsupportedError, match="ASCII BAP file") as ei:
        parse_fap(f"{version} body 25 1\n", "b.fap")
    assert ei.value.location() == "b.fap:1:1"


def test_d14_4_unknown_version_warns_and_reads_as_21():
    s = parse_fap(fap_text([(mask_line(3), "0 1")], header="1.9 x 25 1"), "v.fap")
    assert s.version == "2.1"
    assert [str(w) for w in s.warnings] == ["v.fap:1:1: warning: unknown version '1.9'; read as 2.1 (D14.4)"]


# -------------------------------------------------------------------------------------------- D14.5

def test_d14_5_header_count_mismatch_is_a_warning():
    text = fap_text([(mask_line(3), "0 1"), (mask_line(3), "1 2")], header="2.1 vis-enc 25 10000")
    s = parse_fap(text, "r.fap")
    assert s.n_frames == 2
    (w,) = s.warnings
    assert isinstance(w, Diagnostic) and (w.line, w.col, w.severity) == (1, 16, "warning")
    assert "header says 10000 frames but the file has 2 records" in w.message


# -------------------------------------------------------------------------------------------- D14.6

def test_d14_6_69_mask_tokens_trailing_zero_accepted():
    s69 = parse_fap(fap_text([(mask_line(3, n=69), "0 5")]))
    s68 = parse_fap(fap_text([(mask_line(3), "0 5")]))
    assert s69 == s68 and s69.warnings == []


def test_d14_6_mask_changes_per_frame():
    s = parse_fap(fap_text([(mask_line(3), "0 5"), (mask_line(3, 19), "1 6 7"), (mask_line(19), "2 8")]))
    assert s.mask[:, 2].tolist() == [True, True, False]
    assert s.mask[:, 18].tolist() == [False, True, True]
    assert s.values[:, 2].tolist() == [5, 6, 0] and s.values[:, 18].tolist() == [0, 7, 8]


# -------------------------------------------------------------------------------------------- D14.7

def test_d14_7_fap1_and_fap2_groups():
    s = parse_fap(fap_text([(mask_line(1, 2, 3), "0 1 10 40 0 1 63 6 20 1 0 512"),
                            (mask_line(2), "1 3 10 0 0 0 1")]))
    assert s.viseme[0].tolist() == [1, 10, 40, 0]
    assert s.expression[0].tolist() == [1, 63, 6, 20, 1, 0]
    assert s.values[0, 2] == 512
    assert s.expression[1].tolist() == [3, 10, 0, 0, 0, 1]
    assert s.mask[1, :3].tolist() == [False, True, False]


def test_d14_7_greta_single_value_fap1_worked_example():
    # Greta's 1-Welcome_1.fap: 69-token mask whose only 1 is FAP 1, value line "0 0".
    s = parse_fap(fap_text([(mask_line(1, n=69), "0 0")], header="2.1 1-Welcome_1 25 1"))
    assert s.frame_numbers.tolist() == [0]
    assert s.viseme[0].tolist() == [0, 0, 63, 0]
    s = parse_fap(fap_text([(mask_line(1, 2, 3), "0 7 1 63 0 0 0 0 100")]))
    assert s.viseme[0].tolist() == [7, 0, 63, 0]
    assert s.expression[0].tolist() == [1, 63, 0, 0, 0, 0] and s.values[0, 2] == 100


def test_d14_7_48_masked_faps_need_49_tokens():
    faps = list(range(3, 21)) + list(range(23, 27)) + list(range(31, 43)) + list(range(48, 61)) + [63]
    assert len(faps) == 48
    vals = " ".join(str(i) for i in range(48))
    s = parse_fap(fap_text([(mask_line(*faps), "0 " + vals)]))
    assert [s.values[0, f - 1] for f in faps] == list(range(48))
    with pytest.raises(ParseError, match="needs 48"):
        parse_fap(fap_text([(mask_line(*faps), "0 " + vals[:-3])]))


def test_d14_7_frame_number_decimal_with_zero_fraction_and_decimal_values():
    s = parse_fap(fap_text([(mask_line(3, 4), "12.0 1.5 -2e2"), (mask_line(3, 4), "13 .25 +7")]))
    assert s.frame_numbers.tolist() == [12, 13]
    assert s.values[:, 2].tolist() == [1.5, 0.25] and s.values[:, 3].tolist() == [-200, 7]
    assert s.frame_numbers.dtype == np.int64 and s.values.dtype == np.float32


# ------------------------------------------------------------------------------------ D14.8 and D6

def test_d6_gaps_map_frames_explicitly():
    # D6 worked example: records for frames 0, 1, 2, 4 at 25 fps
    s = parse_fap(fap_text([(mask_line(3), "0 100"), (mask_line(), "1"), (mask_line(19), "2 300"),
                            (mask_line(3), "4 400")]))
    assert s.frame_numbers.tolist() == [0, 1, 2, 4]
    assert s.times.tolist() == pytest.approx([0, 0.04, 0.08, 0.16])
    assert s.n_frames == 4 and s.duration == pytest.approx(0.2)


def test_d14_8_repeated_frame_number_worked_example():
    text = fap_text([(mask_line(3), "0 1"), (mask_line(3), "1 1"), (mask_line(3), "1 1")])
    with pytest.raises(ParseError, match="does not increase") as ei:
        parse_fap(text, "f.fap")
    assert (ei.value.lineno, ei.value.colno) == (7, 1)


def test_d14_8_decreasing_frame_number():
    text = fap_text([(mask_line(3), "5 1"), (mask_line(3), "  3 1")])
    with pytest.raises(ParseError) as ei:
        parse_fap(text, "f.fap")
    assert (ei.value.lineno, ei.value.colno) == (5, 3)
    assert "frame 5" in ei.value.msg


# ------------------------------------------------------------------------------------------- D14.10

def test_d14_10_lenient_truncated_last_record_dropped():
    text = fap_text([(mask_line(3), "0 1")]) + mask_line(3) + "\n"
    s = parse_fap(text, "t.fap", lenient=True)
    assert s.n_frames == 1
    assert any("truncated last record was dropped" in w.message and w.line == 4 for w in s.warnings)


def test_d14_10_lenient_extra_tokens_ignored():
    s = parse_fap(fap_text([(mask_line(3), "0 1 2 3")]), "x.fap", lenient=True)
    assert s.values[0, 2] == 1 and s.mask[0].sum() == 1
    (w,) = s.warnings
    assert (w.line, w.col) == (3, 5) and "2 extra tokens" in w.message and "ignored" in w.message


def test_d14_10_lenient_69th_mask_token_ignored():
    s = parse_fap(fap_text([(mask_line(3, n=69, extra="1"), "0 1")]), "m.fap", lenient=True)
    assert s.values[0, 2] == 1
    (w,) = s.warnings
    assert (w.line, w.col) == (2, 137) and "mask token 69 is '1'; ignored" in w.message


# ------------------------------------------------------------------------------------------- D10

def _one(fap: int, value: str, **kw) -> FapStream:
    return parse_fap(fap_text([(mask_line(fap), "0 " + value)]), "r.fap", **kw)


def test_d10_open_jaw_worked_examples():
    w = _one(3, "5000").warnings
    assert [str(x) for x in w] == [
        "r.fap:3:3: warning: FAP 3 (open_jaw) = 5000 MNS is outside its documented range 0..4320"]
    assert "outside its documented range 0..4320" in _one(3, "-100").warnings[0].message
    with pytest.raises(ParseError, match="beyond the bitstream limit ±7440") as ei:
        _one(3, "8000")
    assert ei.value.location() == "r.fap:3:3"
    with pytest.raises(ParseError, match="documented range 0..4320"):
        _one(3, "5000", range_check="strict")
    assert "bitstream limit" in _one(3, "8000", range_check="lenient").warnings[0].message


def test_d10_other_worked_examples():
    assert _one(48, "316200").warnings == []                 # R = ±316200 = ±L
    with pytest.raises(ParseError, match="bitstream limit"):
        _one(48, "316201")
    assert "-1080..1080" in _one(19, "1500").warnings[0].message   # R_19 = ±1080, L = 1860
    with pytest.raises(ParseError):
        _one(19, "1900")
    assert "-680..680" in _one(63, "700").warnings[0].message       # 680, not 720
    assert _one(63, "680").warnings == []


def test_d10_message_examples_positions():
    # walk.fap:7:15: error: FAP 3 (open_jaw) value 'nan' is not a finite number
    walk = fap_text([(mask_line(3), "0 1"), (mask_line(3), "1 1"), (mask_line(3), "2" + " " * 13 + "nan")])
    with pytest.raises(ParseError) as ei:
        parse_fap(walk, "walk.fap")
    assert ei.value.location() == "walk.fap:7:15"
    assert ei.value.msg == "FAP 3 (open_jaw) value 'nan' is not a finite number"
    # talk.fap:9:3: error: viseme_select1 = 15 is outside 0..14
    talk = fap_text([(mask_line(1), f"{i} 1 2 3 0") for i in range(3)] + [(mask_line(1), "3 15 0 63 0")])
    with pytest.raises(ParseError) as ei:
        parse_fap(talk, "talk.fap")
    assert ei.value.location() == "talk.fap:9:3" and ei.value.msg == "viseme_select1 = 15 is outside 0..14"
    # walk.fap:11:22: warning: FAP 3 (open_jaw) = 5000 MNS is outside its documented range 0..4320
    walk2 = fap_text([(mask_line(3), f"{i} 1") for i in range(4)] + [(mask_line(3), "4" + " " * 20 + "5000")])
    (w,) = parse_fap(walk2, "walk.fap").warnings
    assert str(w) == "walk.fap:11:22: warning: FAP 3 (open_jaw) = 5000 MNS is outside its documented range 0..4320"


def test_d10_range_warnings_are_summarised_per_fap():
    s = parse_fap(fap_text([(mask_line(3), f"{i} {5000 + i}") for i in range(5)]), "s.fap")
    (w,) = s.warnings
    assert (w.line, w.extra["count"]) == (3, 5) and "4 more values" in w.message


# -------------------------------------------------------------------------------------- real files

README_FACTS = {
    # file: (version, name, fps, frames, first, last, masked FAP numbers (union), value min, max)
    "xface/anger.fap": ("2.1", r"C:\Users\balci\Work\FACE\exml2fap\files\TempFile", 25, 108, 0, 107,
                        [*range(3, 21), *range(23, 27), *range(31, 43), *range(48, 61), 63], -3830, 1787),
    "xface/joy.fap": ("2.1", r"C:\Users\balci\Work\FACE\exml2fap\files\TempFile", 25, 108, 0, 107,
                      [*range(3, 27), *range(39, 43), *range(48, 61), 63], -3622, 1414),
    "xface/hate.fap": ("2.1", r"C:\Users\balci\Work\FACE\exml2fap\files\TempFile", 25, 107, 0, 106,
                       [*range(3, 21), *range(23, 27), *range(31, 43), *range(48, 64)], -2670, 3348),
    "vreng/jag.fap": ("2.0", "jag", 5, 169, 0, 168, list(range(3, 69)), -46594, 56298),
    "vreng/eyes.fap": ("2.0", "eyes.fap", 2, 52, 1, 52, list(range(19, 27)), -500, 1080),
}


@pytest.mark.parametrize("rel", sorted(README_FACTS))
def test_real_files_read_with_readme_facts(realdata, rel):
    version, name, fps, frames, first, last, faps, lo, hi = README_FACTS[rel]
    s = read_fap(realdata / rel)
    assert (s.version, s.name, s.fps, s.n_frames) == (version, name, fps, frames)
    assert (int(s.frame_numbers[0]), int(s.frame_numbers[-1])) == (first, last)
    assert np.array_equal(s.frame_numbers, np.arange(first, last + 1))
    assert (np.flatnonzero(s.mask.any(axis=0)) + 1).tolist() == faps
    assert (s.values[s.mask].min(), s.values[s.mask].max()) == (lo, hi)
    assert not any("header says" in w.message for w in s.warnings)     # header count agrees
    assert all(w.severity == "warning" for w in s.warnings)
    # the chunked reader gives the same records
    chunks = list(iter_fap(realdata / rel, chunk=16))
    assert sum(c.n_frames for c in chunks) == frames
    assert np.array_equal(np.concatenate([c.values for c in chunks]), s.values)


def test_real_anger_lf_and_crlf_identical(realdata):
    a = read_fap(realdata / "xface/anger.fap")
    b = read_fap(realdata / "xface/anger_crlf.fap")
    assert a == b and np.array_equal(a.record_lines, b.record_lines)


def test_real_hate_mask_changes(realdata):
    s = read_fap(realdata / "xface/hate.fap")
    per = s.mask.sum(axis=1)
    assert per[:33].tolist() == [48] * 33 and per[33:39].tolist() == [50] * 6
    assert per[39:106].tolist() == [48] * 67 and per[106] == 40
    assert s.mask[33:39, 18:20].all() and not s.mask[106, 30:38].any()


def test_real_jag_head_rotation_ranges(realdata):
    s = read_fap(realdata / "vreng/jag.fap")
    ranges = [(s.values[:, c].min(), s.values[:, c].max()) for c in (47, 48, 49)]
    assert ranges == [(-23325, 8924), (-46594, 56298), (-34026, 26200)]
    assert int((s.values[:, 2:] == 0).all(axis=0).sum()) == 28
    assert s.times[1] == pytest.approx(0.2)


def test_header_only_files():
    s = parse_fap("2.1 empty 25 0\n", "e.fap")
    assert s.n_frames == 0 and s.warnings == [] and s.duration == 0.0
    assert s.mask.shape == (0, 68) and s.values.dtype == np.float32
    (w,) = parse_fap("2.1 empty 25 3", "e.fap").warnings          # no final line end either
    assert "header says 3 frames but the file has 0 records" in w.message


def test_legacy_packing_is_named_only_for_packed_values():
    with pytest.raises(ParseError) as small:
        parse_fap(fap_text([(mask_line(1), "0 100")]))
    assert "outside 0..14" in small.value.msg and "packed" not in small.value.msg
    # v1 = 3, v2 = 10, blend = 40: 3*10000+100000 + 10*100+1000 + 40+10 = 132050
    with pytest.raises(ParseError, match="legacy packed Xface FAP 1") as packed:
        parse_fap(fap_text([(mask_line(1), "0 132050")]))
    assert packed.value.msg.startswith("viseme_select1 = 132050 is outside 0..14")


def test_read_fap_file_objects_and_missing_file(tmp_path):
    import io

    text = fap_text([(mask_line(3), "0 5")])
    assert read_fap(io.BytesIO(text.encode())).values[0, 2] == 5
    assert read_fap(io.StringIO(text)).values[0, 2] == 5
    with pytest.raises(ParseError, match="cannot read") as ei:
        read_fap(tmp_path / "missing.fap")
    assert ei.value.location().endswith("missing.fap")
