"""Writer (D14.11) and round trips: ``parse_fap(format_fap(s)) == s`` exactly (hypothesis), the chunked
reader agrees with the bulk reader, atomic writes, and ``check_values`` for streams made in code."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mpeg4fa import spec
from mpeg4fa.errors import ExportError, ParseError, ValidationError
from mpeg4fa.fap import FapStream, check_values, format_fap, iter_fap, parse_fap, read_fap, write_fap
from mpeg4fa.fap.checks import LIMIT
from mpeg4fa.fap.writer import format_float32

from test_fap_read import fap_text, mask_line


@st.composite
def streams(draw, max_frames: int = 12) -> FapStream:
    T = draw(st.integers(0, max_frames))
    gaps = draw(st.lists(st.integers(1, 1000), min_size=T, max_size=T))
    start = draw(st.integers(0, 10 ** 6))
    frames = (start + np.cumsum(gaps) - gaps[0]) if T else np.zeros(0, np.int64)
    fps = draw(st.one_of(st.integers(1, 120).map(float),
                         st.floats(1e-3, 1e4, allow_nan=False, allow_infinity=False)))
    name = draw(st.text(st.characters(min_codepoint=33, max_codepoint=0x2FF, exclude_characters="#"),
                        min_size=1, max_size=8).map(lambda s: s.strip()).filter(bool) |
                st.just("AU Interpolation_3.fap"))
    s = FapStream.empty(T, fps=fps, name=name)
    s.frame_numbers = np.asarray(frames, np.int64)
    bits = draw(st.lists(st.integers(0, 2 ** 68 - 1) | st.sampled_from([0, 2 ** 68 - 1, 1, 2, 3]),
                         min_size=T, max_size=T))
    for t in range(T):
        m = np.array([(bits[t] >> k) & 1 for k in range(68)], bool)
        s.mask[t] = m
        cols = np.flatnonzero(m[2:]) + 2
        unit = draw(st.lists(st.one_of(st.integers(-1000, 1000).map(float),
                                       st.floats(-1, 1, width=32, allow_nan=False, allow_infinity=False)),
                             min_size=cols.size, max_size=cols.size))
        s.values[t, cols] = np.clip(np.asarray(unit, np.float64) / 1000.0 * LIMIT[cols] if t % 2 else
                                    np.asarray(unit, np.float64), -LIMIT[cols], LIMIT[cols])
        if m[0]:
            s.viseme[t] = [draw(st.integers(0, 14)), draw(st.integers(0, 14)), draw(st.integers(0, 63)),
                           draw(st.integers(0, 1))]
        if m[1]:
            s.expression[t] = [draw(st.integers(0, 6)), draw(st.integers(0, 63)), draw(st.integers(0, 6)),
                               draw(st.integers(0, 63)), draw(st.integers(0, 1)), draw(st.integers(0, 1))]
    return s


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(streams())
def test_roundtrip_exact(s):
    text = format_fap(s)
    back = parse_fap(text)
    assert back == s
    assert parse_fap(text, _force_slow=True) == s          # the reference path agrees
    assert format_fap(back) == text                          # canonical text is a fixed point
    assert all(w.code == "D10" for w in back.warnings)       # only range warnings, never structure


@settings(max_examples=300, deadline=None)
@given(st.floats(width=32, allow_nan=False, allow_infinity=False))
def test_float32_shortest_text_reads_back(x):
    s = format_float32(x)
    assert np.float32(float(s)) == np.float32(x)
    if float(x).is_integer() and abs(x) < 2 ** 63:
        # D14.11: integral values as integers; -0 keeps its sign (issue #29: -0 round-trips)
        assert s == ("-0" if x == 0 and np.signbit(x) else str(int(x)))
        return
    # shortest: no other text of the shortest float32 digits is shorter (positional or exponent form)
    alt = [repr(float(np.float32(x))), str(np.float32(x))]
    assert all(len(s) <= len(a) for a in alt if np.float32(float(a)) == np.float32(x))


def test_d14_11_writer_layout():
    s = FapStream.empty(2, fps=25.0, name="")
    s.frame_numbers[:] = [0, 7]
    s.mask[0, 0] = True
    s.viseme[0] = [0, 0, 63, 0]                 # Greta's single value read as 4 values
    s.set_fap(3, [512.0, 0.5], slice(None))
    text = format_fap(s)
    lines = text.split("\n")
    assert "\r" not in text and text.endswith("\n")
    assert lines[0] == "2.1 mpeg4fa 25 2"
    assert len(lines[1].split(" ")) == 68 and set(lines[1].split(" ")) == {"0", "1"}
    assert lines[2] == "0 0 0 63 0 512"
    assert lines[4] == "7 0.5"
    s.fps = 29.97
    assert format_fap(s).startswith("2.1 mpeg4fa 29.97 2\n")


def test_convert_greta_dialect_canonically():
    text = fap_text([(mask_line(1, 3, n=69), "0 4 100")], header="2.1 AU Interpolation_3.fap 25 1")
    out = format_fap(parse_fap(text))
    assert out == f"2.1 AU Interpolation_3.fap 25 1\n{mask_line(1, 3)}\n0 4 0 63 0 100\n"


def test_writer_refuses_bad_streams(tmp_path):
    s = FapStream.empty(2)
    s.frame_numbers[:] = [3, 3]
    with pytest.raises(ValidationError, match="does not increase"):
        format_fap(s)
    s = FapStream.empty(1)
    s.set_fap(3, np.nan)
    with pytest.raises(ValidationError, match="not a finite number"):
        write_fap(s, tmp_path / "x.fap")
    assert list(tmp_path.iterdir()) == []                   # nothing written
    s = FapStream.empty(1, name="two\nlines")
    with pytest.raises(ValidationError, match="line break"):
        format_fap(s)


def test_write_is_atomic_and_read_back(tmp_path):
    s = FapStream.empty(3, fps=30.0, name="atomic")
    s.set_fap(48, [1000.0, -2000.5, 3.25])
    p = tmp_path / "out.fap"
    write_fap(s, p)
    assert read_fap(p) == s
    assert sorted(x.name for x in tmp_path.iterdir()) == ["out.fap"]
    with pytest.raises(ExportError):
        write_fap(s, tmp_path / "missing" / "out.fap")


def test_check_values_for_code_made_streams():
    s = FapStream.empty(2)
    s.set_fap(3, [5000.0, 100.0])
    (w,) = check_values(s)
    assert "FAP 3 (open_jaw) = 5000 MNS is outside its documented range 0..4320" in w.message
    with pytest.raises(ValidationError, match="documented range"):
        check_values(s, range_check="strict")
    s.set_fap(3, [8000.0, 0.0])
    with pytest.raises(ValidationError, match="bitstream limit"):
        check_values(s)
    assert len(check_values(s, range_check="lenient")) == 1
    s = FapStream.empty(1)
    s.mask[0, 0] = True
    s.viseme[0] = [15, 0, 0, 0]
    with pytest.raises(ValidationError, match="viseme_select1 = 15 is outside 0..14"):
        check_values(s)
    with pytest.raises(ValidationError, match="range_check"):
        check_values(s, range_check="loose")


# ------------------------------------------------------------------------------------------- chunks

def _big_text(n: int) -> str:
    rng = np.random.default_rng(1)
    recs = []
    for i in range(n):
        faps = [3, 4, 19] if i % 7 else [3, 4, 19, 48]
        vals = " ".join(str(int(v)) for v in rng.integers(-50, 50, len(faps)))
        recs.append((mask_line(*faps), f"{2 * i} {vals}"))
    return fap_text(recs)


@pytest.mark.parametrize("chunk", [1, 3, 50, 100, 1000])
def test_iter_fap_chunks_equal_bulk(tmp_path, chunk):
    p = tmp_path / "big.fap"
    p.write_text(_big_text(100).replace("\n", "\r\n"), newline="")
    bulk = read_fap(p)
    parts = list(iter_fap(p, chunk=chunk))
    assert [len(c) for c in parts[:-1]] == [chunk] * (len(parts) - 1) and 0 < len(parts[-1]) <= chunk
    assert np.array_equal(np.concatenate([c.values for c in parts]), bulk.values)
    assert np.array_equal(np.concatenate([c.frame_numbers for c in parts]), bulk.frame_numbers)
    assert np.array_equal(np.concatenate([c.record_lines for c in parts]), bulk.record_lines)
    assert all(c.name == "test" and c.fps == 25.0 for c in parts)
    joined = FapStream.concatenate(parts)
    assert joined == bulk and np.array_equal(joined.record_lines, bulk.record_lines)


def test_iter_fap_header_warning_last_chunk_and_boundary_errors(tmp_path):
    p = tmp_path / "w.fap"
    p.write_text(fap_text([(mask_line(3), f"{i} 1") for i in range(4)], header="2.1 x 25 10000"))
    parts = list(iter_fap(p, chunk=2))
    assert len(parts) == 2 and parts[0].warnings == []
    assert "header says 10000" in parts[1].warnings[0].message
    p.write_text(fap_text([(mask_line(3), f"{i} 1") for i in (0, 1, 1, 2)]))
    with pytest.raises(ParseError) as ei:
        list(iter_fap(p, chunk=2))
    assert (ei.value.lineno, ei.value.colno) == (7, 1)
    p.write_text(fap_text([(mask_line(3), f"{i} 1") for i in range(2)]) + mask_line(3) + "\n")
    with pytest.raises(ParseError, match="truncated"):
        list(iter_fap(p, chunk=2))
    assert sum(len(c) for c in iter_fap(p, chunk=2, lenient=True)) == 2
    p.write_text("2.1 empty 25 0\n")
    (only,) = list(iter_fap(p))
    assert only.n_frames == 0 and only.name == "empty"


def _peak(path, chunk: int) -> tuple[int, int]:
    tracemalloc.start()
    n = 0
    for c in iter_fap(path, chunk=chunk):
        n += len(c)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return n, peak


def test_iter_fap_memory_is_o_chunk(tmp_path):
    small, big = tmp_path / "small.fap", tmp_path / "big.fap"
    small.write_text(_big_text(8000))
    big.write_text(_big_text(40000))                   # ~6 MB of text
    n_small, peak_small = _peak(small, 256)
    n_big, peak_big = _peak(big, 256)
    assert (n_small, n_big) == (8000, 40000)
    assert peak_big < 1.3 * peak_small + 100_000, (peak_small, peak_big)   # does not grow with the file
    assert peak_big < big.stat().st_size / 2


def test_spec_ranges_used_by_checks():
    # L_f = 1860 QP_f (D10), independent of the checks module's own table
    assert [LIMIT[f - 1] for f in (3, 19, 48)] == [1860 * spec.fap(f).quant_step for f in (3, 19, 48)]


@pytest.mark.parametrize("eol", ["\n", "\r\n", "\r"])
@pytest.mark.parametrize("read_size", [7, 64, 1 << 18])
def test_iter_fap_line_ends_across_read_blocks(tmp_path, monkeypatch, eol, read_size):
    import mpeg4fa.fap.reader as R

    monkeypatch.setattr(R, "_READ_SIZE", read_size)
    text = ("# lead comment\n2.1 caf\u00e9 25 3\n\n" + mask_line(3, 4) + "\n0 1 2\n# mid\n" + mask_line(3) + "\n"
            "2\t5\n" + mask_line(3) + "\n3 7")                       # no final line end
    data = b"\xef\xbb\xbf" + text.replace("\n", eol).encode("latin-1")   # BOM, then Latin-1 (not UTF-8)
    p = tmp_path / "e.fap"
    p.write_bytes(data)
    bulk = read_fap(p)
    assert bulk.name == "caf\u00e9" and bulk.frame_numbers.tolist() == [0, 2, 3]
    assert bulk.record_lines.tolist() == [5, 8, 10]
    for chunk in (1, 2, 5):
        parts = list(iter_fap(p, chunk=chunk))
        assert all(c.name == "caf\u00e9" for c in parts)
        assert np.concatenate([c.record_lines for c in parts]).tolist() == [5, 8, 10]
        assert np.array_equal(np.concatenate([c.values for c in parts]), bulk.values)


def test_iter_fap_error_positions_match_bulk(tmp_path, monkeypatch):
    import mpeg4fa.fap.reader as R

    monkeypatch.setattr(R, "_READ_SIZE", 100)
    recs = [(mask_line(3), f"{i} {i}") for i in range(40)]
    recs[33] = (mask_line(3), "33 \u00e9")
    p = tmp_path / "e.fap"
    p.write_text("# x\r\n" + fap_text(recs).replace("\n", "\r\n"), encoding="utf-8", newline="")
    with pytest.raises(ParseError) as bulk:
        read_fap(p)
    with pytest.raises(ParseError) as streamed:
        list(iter_fap(p, chunk=8))
    assert (bulk.value.lineno, bulk.value.colno) == (streamed.value.lineno, streamed.value.colno) == (70, 4)
    assert type(streamed.value.lineno) is int
    assert "'\u00e9' is not a number" in streamed.value.msg


def test_iter_fap_refuses_an_endless_line(tmp_path, monkeypatch):
    import mpeg4fa.fap.reader as R
    from mpeg4fa.errors import LimitError

    monkeypatch.setattr(R, "MAX_LINE", 1000)
    monkeypatch.setattr(R, "_READ_SIZE", 256)
    p = tmp_path / "long.fap"
    p.write_text("2.1 x 25 1\n# " + "x" * 5000 + "\n")
    with pytest.raises(LimitError) as ei:
        list(iter_fap(p))
    assert (ei.value.lineno, ei.value.colno) == (2, 1)


@pytest.mark.parametrize("rel", ["xface/anger.fap", "xface/hate.fap", "xface/joy.fap", "vreng/jag.fap",
                                 "vreng/eyes.fap"])
def test_real_files_rewrite_canonically(realdata, rel):
    s = read_fap(realdata / rel)
    text = format_fap(s)
    back = parse_fap(text)
    assert text.splitlines()[0].startswith("2.1 ") and "\r" not in text
    assert all(len(line.split(" ")) == 68 for line in text.splitlines()[1::2])
    assert (back.name, back.fps) == (s.name, s.fps)
    assert np.array_equal(back.frame_numbers, s.frame_numbers) and np.array_equal(back.mask, s.mask)
    assert np.array_equal(back.values, s.values)
    if s.version == "2.1":
        assert back == s


def test_header_name_keeps_non_breaking_space():
    # D14.3: only spaces and tabs separate header tokens; a no-break space is part of the name (found by
    # the round-trip property test)
    from mpeg4fa.fap import FapStream, format_fap, parse_fap

    s = FapStream.empty(0, fps=1.0, name="0\xa00")
    assert parse_fap(format_fap(s)).name == "0\xa00"
    assert parse_fap(format_fap(FapStream.empty(0, fps=1.0, name="a \t b"))).name == "a b"
