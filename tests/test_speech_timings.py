"""Timing readers: plain, MBROLA .pho, TextGrid, espeak events, Polly, Azure — values, positioned errors,
round trips, fuzz."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mpeg4fa.errors import ParseError
from mpeg4fa.speech import (format_pho, format_plain, format_textgrid, parse_azure, parse_espeak_events,
                            parse_pho, parse_plain, parse_polly, parse_textgrid, parse_timings, read_timings)
from mpeg4fa.speech.timings import LAST_EVENT_S, Timings


def _err(fn, doc, *args):
    with pytest.raises(ParseError) as ei:
        fn(doc, "t.txt", *args)
    return ei.value


# ---------------------------------------------------------------------------------------------- plain
def test_plain_values_and_comments():
    t = parse_plain("# header\n\np 0 0.1\r\nA: 0.1 0.35\n// note\n_ 0.5 0.6\n", "t.txt")
    assert t.labels == ["p", "A:", "_"]
    assert np.allclose(t.start, [0, 0.1, 0.5]) and np.allclose(t.end, [0.1, 0.35, 0.6])
    assert t.positions == [(3, 1), (4, 1), (6, 1)]
    # a '#' label with two numbers is a record (SAMPA pause), not a comment
    assert parse_plain("# 0 0.2\n", "t.txt").labels == ["#"]


@pytest.mark.parametrize("doc, line, col, text", [
    ("p 0 0.1\nb 0.1 x\n", 2, 7, "end time"),
    ("p 0 0.1\nb 0.1\n", 2, 6, "found 2 field"),
    ("p 0 0.1 7\n", 1, 9, "4th field"),
    ("p 0 nan\n", 1, 5, "not finite"),
    ("p 0.2 0.1\n", 1, 1, "before its start"),
    ("p 0 0.2\nb 0.1 0.3\n", 2, 1, "overlap"),
    ("p -1 0.2\n", 1, 1, "negative"),
    ("p 0 0.1\nb 0.1 1e9\n", 2, 1, "beyond the limit"),
])
def test_plain_errors_are_positioned(doc, line, col, text):
    e = _err(parse_plain, doc)
    assert (e.lineno, e.colno) == (line, col) and text in e.msg
    assert str(e).startswith(f"t.txt:{line}:{col}: ")


# ---------------------------------------------------------------------------------------------- pho
def test_pho_cumulative_durations_and_pitch():
    doc = "; MBROLA\n_ 50\nh 62 0 120 50 130\n@ 50 ; schwa\nl 107\n"
    t = parse_pho(doc, "x.pho")
    assert t.labels == ["_", "h", "@", "l"]
    assert np.allclose(t.start, [0, 0.05, 0.112, 0.162])
    assert np.allclose(t.end, [0.05, 0.112, 0.162, 0.269])
    assert t.alphabet == "sampa"


@pytest.mark.parametrize("doc, line, col, text", [
    ("h 62 0 120 50\n", 1, 14, "no pitch"),
    ("h x\n", 1, 3, "duration"),
    ("h -5\n", 1, 3, "negative"),
    ("a 50\nh 62 150 120\n", 2, 6, "outside 0..100"),
    ("h\n", 1, 2, "expected 'phoneme duration_ms"),
])
def test_pho_errors(doc, line, col, text):
    e = _err(parse_pho, doc)
    assert (e.lineno, e.colno) == (line, col) and text in e.msg


# ---------------------------------------------------------------------------------------------- TextGrid
LONG_TG = '''File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 0.9
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 0.9
        intervals: size = 2
        intervals [1]:
            xmin = 0
            xmax = 0.1
            text = ""
        intervals [2]:
            xmin = 0.1
            xmax = 0.9
            text = "bob"
    item [2]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 0.9
        intervals: size = 4
        intervals [1]:
            xmin = 0
            xmax = 0.1
            text = ""
        intervals [2]:
            xmin = 0.1
            xmax = 0.3
            text = "B"
        intervals [3]:
            xmin = 0.3
            xmax = 0.6
            text = "AA1"
        intervals [4]:
            xmin = 0.6
            xmax = 0.9
            text = "B"
'''

SHORT_TG = '''File type = "ooTextFile"
Object class = "TextGrid"

0
0.9
<exists>
1
"IntervalTier"
"phone"
0
0.9
3
0
0.3
"p"
0.3
0.6
"a ""quoted"""
0.6
0.9
""
'''


def test_textgrid_long_form_mfa():
    t = parse_textgrid(LONG_TG, "a.TextGrid")
    assert t.labels == ["B", "AA1", "B"]
    assert np.allclose(t.start, [0.1, 0.3, 0.6]) and np.allclose(t.end, [0.3, 0.6, 0.9])
    assert t.words == [(0.1, "bob")] and t.duration == 0.9
    line = LONG_TG.splitlines().index('            text = "B"') + 1
    assert t.positions[0] == (line, 20)  # the quoted label


def test_textgrid_short_form_and_quotes():
    t = parse_textgrid(SHORT_TG, "a.TextGrid")
    assert t.labels == ["p", 'a "quoted"']


def test_textgrid_utf16_file(tmp_path):
    p = tmp_path / "x.TextGrid"
    p.write_bytes(LONG_TG.replace('"B"', '"ʃ"').encode("utf-16"))
    assert read_timings(p).labels == ["ʃ", "AA1", "ʃ"]


def test_textgrid_errors():
    e = _err(parse_textgrid, LONG_TG.replace("xmax = 0.6\n            text", "xmax = oops\n            text"))
    assert e.lineno == LONG_TG.splitlines().index("            xmax = 0.6") + 1 and "number" in e.msg
    e = _err(parse_textgrid, LONG_TG.replace('"IntervalTier"\n        name = "phones"', '"Bogus"\n        name = "phones"'))
    assert "unknown tier class" in e.msg
    e = _err(parse_textgrid, LONG_TG[:600])
    assert "unexpected end of file" in e.msg
    with pytest.raises(ParseError, match="no interval tier named 'x'"):
        parse_textgrid(LONG_TG, "a", tier="x")
    e = _err(parse_textgrid, 'File type = "ooTextFile"\nObject class = "Pitch"\n')
    assert (e.lineno, "Pitch" in e.msg) == (2, True)


def test_textgrid_round_trip():
    t = Timings(["h", "@", "l", "oU"], [0.0, 0.05, 0.2, 0.3], [0.05, 0.12, 0.3, 0.55], duration=0.7)
    back = parse_textgrid(format_textgrid(t), "r")
    assert back.labels == t.labels and np.array_equal(back.start, t.start) and np.array_equal(back.end, t.end)
    assert back.duration == 0.7


# ---------------------------------------------------------------------------------------------- JSON formats
def test_espeak_fixture(realdata):
    for p in sorted((realdata / "speech").glob("*.json")):
        events = json.loads(p.read_text())
        ph = [(e["phoneme"], e["audio_position_ms"] / 1000) for e in events if e["type"] == "phoneme"]
        t = read_timings(p)
        assert t.alphabet == "espeak"
        # every phoneme event starts a segment, except zero-length pauses (the final "_" at the audio end)
        expect = [(lab, s) for k, (lab, s) in enumerate(ph)
                  if not (lab.startswith("_") and (k + 1 == len(ph) or ph[k + 1][1] == s))]
        assert [(a, float(b)) for a, b in zip(t.labels, t.start)] == expect
        assert np.allclose(t.end[:-1], t.start[1:])
        assert t.duration == pytest.approx(max(e["audio_position_ms"] for e in events) / 1000)
        assert len(t.words) == sum(e["type"] == "word" for e in events)


def test_espeak_marks_and_errors():
    doc = ('[{"type": "phoneme", "audio_position_ms": 0, "phoneme": "h"},\n'
           '{"type": "mark", "audio_position_ms": 40, "name": "emo::-)"},\n'
           '{"type": "phoneme", "audio_position_ms": 50, "phoneme": "i:"},\n'
           '{"type": "end", "audio_position_ms": 200}]')
    t = parse_espeak_events(doc, "e.json")
    assert t.labels == ["h", "i:"] and np.allclose(t.end, [0.05, 0.2])
    assert [(b.time, b.name) for b in t.bookmarks] == [(0.04, "emo::-)")]
    e = _err(parse_espeak_events, doc.replace('"audio_position_ms": 50', '"audio_position_ms": "x"'))
    assert e.lineno == 3 and "not a finite number" in e.msg
    e = _err(parse_espeak_events, doc.replace("}]", "} oops]"))
    assert e.lineno == 4
    e = _err(parse_espeak_events, '[{"type": "phoneme", "audio_position_ms": 5}]')
    assert "phoneme name" in e.msg


def test_polly_speech_marks():
    doc = ('{"time":6,"type":"word","start":0,"end":5,"value":"Mary"}\n'
           '{"time":6,"type":"viseme","value":"p"}\n'
           '{"time":73,"type":"viseme","value":"E"}\n'
           '{"time":180,"type":"ssml","value":"emo:joy"}\n'
           '{"time":243,"type":"viseme","value":"sil"}\n')
    t = parse_polly(doc, "m.marks")
    assert t.labels == ["p", "ɚ", "_"] and t.alphabet == "ipa"
    assert np.allclose(t.start, [0.006, 0.073, 0.243])
    assert t.end[-1] == pytest.approx(0.243 + LAST_EVENT_S)
    assert t.bookmarks[0].name == "emo:joy" and t.words == [(0.006, "Mary")]
    e = _err(parse_polly, doc.replace('"value":"E"', '"value":"Q"'))
    assert e.lineno == 3 and "unknown Polly viseme 'Q'" in e.msg
    e = _err(parse_polly, doc.replace('"time":243', '"time":50'))
    assert e.lineno == 5 and "back in time" in e.msg


def test_azure_visemes():
    doc = '[{"VisemeId": 0, "AudioOffset": 500000}, {"VisemeId": 21, "AudioOffset": 1000000},\n {"viseme_id": 2, "audio_offset": 1500000}]'
    t = parse_azure(doc, "a.json")
    assert t.labels == ["_", "p", "ɑ"]
    assert np.allclose(t.start, [0.05, 0.1, 0.15])
    e = _err(parse_azure, doc.replace('"viseme_id": 2', '"viseme_id": 22'))
    assert e.lineno == 2 and "outside 0..21" in e.msg
    assert parse_timings(doc, "a.json").labels == t.labels  # auto-detected
    assert parse_azure('{"visemes": [{"VisemeId": 6, "offset_ms": 10}]}', "w").labels == ["i"]


def test_format_detection(tmp_path):
    (tmp_path / "a.pho").write_text("p 100\n")
    (tmp_path / "a.txt").write_text("p 0 0.1\n")
    (tmp_path / "a.marks").write_text('{"time": 0, "type": "viseme", "value": "p"}\n')
    assert read_timings(tmp_path / "a.pho").alphabet == "sampa"
    assert read_timings(tmp_path / "a.txt").labels == ["p"]
    assert read_timings(tmp_path / "a.marks").labels == ["p"]
    with pytest.raises(ParseError, match="cannot read"):
        read_timings(tmp_path / "missing.txt")
    (tmp_path / "bad.txt").write_bytes(b"p 0 0.1\n\xff\xfe\xfa 1 2\n")
    with pytest.raises(ParseError) as ei:
        read_timings(tmp_path / "bad.txt")
    assert ei.value.byte_offset == 8


# ---------------------------------------------------------------------------------------------- properties
_labels = st.sampled_from(["p", "b", "A:", "i:", "S", "tS", "@U", "_", "{"])


@st.composite
def timings(draw):
    n = draw(st.integers(0, 20))
    durs = draw(st.lists(st.floats(0.0, 0.5, allow_nan=False), min_size=n, max_size=n))
    gaps = draw(st.lists(st.sampled_from([0.0, 0.0, 0.013, 0.25]), min_size=n, max_size=n))
    start, end, cur = [], [], 0.0
    for d, g in zip(durs, gaps):
        cur += g
        start.append(cur)
        cur += d
        end.append(cur)
    return Timings(draw(st.lists(_labels, min_size=n, max_size=n)), start, end)


@settings(max_examples=60, deadline=None)
@given(timings())
def test_plain_round_trip(t):
    back = parse_plain(format_plain(t), "r")
    assert back.labels == t.labels and np.array_equal(back.start, t.start) and np.array_equal(back.end, t.end)


@settings(max_examples=60, deadline=None)
@given(timings())
def test_pho_round_trip(t):
    back = parse_pho(format_pho(t), "r")
    expect, cur = [], 0.0
    for lab, s, e in zip(t.labels, t.start, t.end):
        if s > cur + 1e-6:
            expect.append(("_", cur, s))       # a gap comes back as a "_" pause
        expect.append((lab, s, e))
        cur = e
    assert back.labels == [x[0] for x in expect]
    assert np.allclose(back.start, [x[1] for x in expect], atol=1e-9)
    assert np.allclose(back.end, [x[2] for x in expect], atol=1e-9)


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=200), st.sampled_from(["plain", "pho", "textgrid", "espeak", "polly", "azure"]))
def test_fuzz_only_parse_errors(doc, fmt):
    try:
        parse_timings(doc, "f", format=fmt)
    except ParseError:
        pass


@settings(max_examples=80, deadline=None)
@given(st.lists(st.sampled_from(['File type = "ooTextFile"', 'Object class = "TextGrid"', "0", "1", "2",
                                 "0.5", '"IntervalTier"', '"TextTier"', '"x"', "<exists>", "[1]", "=", '"',
                                 "size = 1", "item []:", "-3"]), max_size=40))
def test_fuzz_textgrid_tokens(parts):
    try:
        parse_textgrid("\n".join(parts), "f")
    except ParseError:
        pass


# ---------------------------------------------------------------------------------------------- registry
def test_registry_lists_the_six_formats_with_their_modules():
    from mpeg4fa.speech import FORMATS
    from mpeg4fa.speech.timings import TimingFormat

    assert list(FORMATS) == ["plain", "pho", "textgrid", "espeak", "polly", "azure"]
    for name, fmt in FORMATS.items():
        assert isinstance(fmt, TimingFormat) and fmt.name == name and fmt.description
        assert fmt.parse.__module__ == f"mpeg4fa.speech.timings.{name}"
    assert [n for n, f in FORMATS.items() if f.write is not None] == ["plain", "pho", "textgrid"]


@pytest.mark.parametrize("path, doc, fmt", [
    ("a.pho", "", "pho"), ("a.TextGrid", "", "textgrid"), ("a.marks", "", "polly"), ("a.jsonl", "{}", "polly"),
    ("a.txt", "p 0 0.1\n", "plain"), ("a", "", "plain"),
    ("a.txt", '\ufeff\n  File type = "ooTextFile"\n', "textgrid"),
    ("a.json", '[{"type": "phoneme", "audio_position_ms": 0, "time": 3}]', "espeak"),
    ("a.json", '[{"VisemeId": 1, "AudioOffset": 0, "time": 1}]', "azure"),
    ("a", '{"visemes": []}', "azure"),
    ("a", '{"time": 0, "type": "viseme", "value": "p"}', "polly"),
    ("a.json", "[]", "espeak"), ("a.json", 'File type = "ooTextFile"', "espeak"),
])
def test_detection_by_suffix_then_content(path, doc, fmt):
    from mpeg4fa.speech.timings import detect_format

    assert detect_format(path, doc.lstrip("\ufeff")) == fmt


def test_a_registered_format_is_parsed_and_detected():
    from mpeg4fa.speech import timings as T

    def parse_csv(doc, source):
        rows = [r.split(",") for r in doc.split("\n") if r]
        return T.Timings([r[0] for r in rows], [float(r[1]) for r in rows], [float(r[2]) for r in rows],
                         alphabet="ipa", source=source)

    fmt = T.TimingFormat("csv", "label,start,end", "ipa", parse_csv, lambda head, ext: 5 if "," in head else 0,
                         suffixes=(".csv",), write=lambda t: "".join(f"{a},{s},{e}\n" for a, s, e in
                                                                     zip(t.labels, t.start, t.end)))
    T.register_timing_format(fmt)
    try:
        assert "csv" in T.FORMATS and T.detect_format("x.csv", "") == "csv" == T.detect_format("x", "p,0,1")
        t = T.parse_timings("p,0,0.1\na,0.1,0.3\n", "x")
        assert t.labels == ["p", "a"] and np.allclose(t.end, [0.1, 0.3])
        assert T.format_timings(t, "csv") == "p,0.0,0.1\na,0.1,0.3\n"
    finally:
        del T.FORMATS["csv"]
    with pytest.raises(ValueError, match="unknown timing format 'csv'"):
        T.parse_timings("p,0,1", "x", format="csv")


def test_format_timings_round_trips_and_refuses_read_only_formats():
    from mpeg4fa.errors import UnsupportedError
    from mpeg4fa.speech.timings import format_timings

    t = parse_plain("p 0 0.1\na 0.1 0.35\n", "t.txt")
    for name in ("plain", "pho", "textgrid"):
        back = parse_timings(format_timings(t, name), "x", format=name)
        assert back.labels == t.labels and np.allclose(back.end, t.end)
    with pytest.raises(UnsupportedError, match="read-only"):
        format_timings(t, "polly")


def test_cli_timing_format_choices_are_the_registry():
    import click

    from mpeg4fa.cli.speech_cmd import lipsync
    from mpeg4fa.speech import FORMATS

    choices = [list(p.type.choices) for p in lipsync.params
               if isinstance(p.type, click.Choice) and "textgrid" in p.type.choices]
    assert choices == [["auto", *FORMATS]]
