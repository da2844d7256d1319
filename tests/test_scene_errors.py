"""Positioned errors and limits of the scene reader: every error class with line AND column asserted.

Expected positions are computed here from the test text (offset of the offending token), independently of
the parser.
"""

from __future__ import annotations

import gzip

import pytest

from mpeg4fa.errors import LimitError, Mpeg4faError, ParseError, UnsupportedError
from mpeg4fa.scene import Limits, load, parse

H = "#VRML V2.0 utf8\n"


def at(text: str, needle: str, nth: int = 0, delta: int = 0) -> tuple[int, int]:
    """(line, col) of the nth occurrence of ``needle`` in ``text`` (+ delta characters)."""
    off = -1
    for _ in range(nth + 1):
        off = text.index(needle, off + 1)
    off += delta
    return text.count("\n", 0, off) + 1, off - text.rfind("\n", 0, off)


def err(text: str, cls: type[Exception] = ParseError, **kw) -> ParseError:
    with pytest.raises(cls) as info:
        parse(text, "face.wrl", **kw)
    e = info.value
    assert str(e).startswith("face.wrl:")
    return e


def pos(e: ParseError) -> tuple[int, int]:
    return e.lineno, e.colno


CASES = [
    # (text, needle for the expected position, fragment of the message)
    (H + "Group {\n  children [ Shap { } ]\n}", "Shap", "unknown node type 'Shap'"),
    (H + "Transform {\n  translaton 1 2 3\n}", "translaton", "unknown field 'translaton' in Transform"),
    (H + "Shape { geometry Box { size 1 2 } }", "}", "expected a number"),
    (H + "IndexedFaceSet { solid 1 }", "1 }", "expected TRUE or FALSE"),
    (H + "Transform { translation 1 2 x }", "x }", "expected a number (translation (SFVec3f)), found 'x'"),
    (H + "Coordinate { point [ 1 2 3, 4 5.5.5 6 ] }", "5.5.5", "bad number '5.5.5'"),
    (H + "IndexedFaceSet { coordIndex [ 0 1 2.5 -1 ] }", "2.5", "expected an integer"),
    (H + "IndexedFaceSet { coordIndex [ 0 1 4294967296 ] }", "4294967296", "32-bit range"),
    (H + "Coordinate {\n  point [ 1 2 3, 4 5 ]\n}", "[ 1 2", "5 values is not a multiple of 3"),
    (H + "FaceDefMesh { displacements [ 0 0 0 1 ] }", "[ 0 0", "4 values is not a multiple of 3"),
    (H + "Coordinate { point [ 1 2 3\nShape { } }", "Shape", "expected a number or ']'"),
    (H + "Group { children [ Shape { }\n", "", "expected ']' to close children"),
    (H + "Group { children [ ] \n", "", "expected '}' to close Group opened at 2:1"),
    (H + "Coordinate { point [ 1 2 3 ", "", "expected ']' to close point"),
    (H + "Coordinate { point [ 0 nan 0 ] }", "nan", "'nan' is not a finite number"),
    (H + "Coordinate { point [ 0 -Infinity 0 ] }", "-Infinity", "is not a finite number"),
    (H + "Coordinate { point [ 0 1e400 0 ] }", "1e400", "overflows float64"),
    (H + "Material { transparency inf }", "inf", "is not a finite number"),
    (H + "WorldInfo { title \"abc }", "\"abc", "unterminated string"),
    (H + "Group { children [ USE Nobody ] }", "Nobody", "USE of undefined name 'Nobody'"),
    (H + "DEF A Group { children [ Group { children [ USE A ] } ] }", "A ]", "cycle"),
    (H + "DEF T TimeSensor { }\nROUTE T.fraction_changed TO Nobody.set_x", "Nobody", "undefined node 'Nobody'"),
    (H + "DEF T TimeSensor { }\nDEF G Group { }\nROUTE T.fraction_changed TO G.set_fraction", "G.set_fraction",
     "no eventIn 'set_fraction'"),
    (H + "DEF T TimeSensor { }\nDEF S ScalarInterpolator { }\nROUTE T.isActive TO S.set_fraction",
     "S.set_fraction", "types must be equal"),
    (H + "Transform { scale 1 1 1 scale 2 2 2 }", "scale 2", "given twice"),
    (H + "TimeSensor { isActive TRUE }", "isActive", "eventOut 'isActive' of TimeSensor cannot be given a value"),
    (H + "Face { fdp Transform { } }", "Transform", "Face.fdp needs a FDP node, found Transform"),
    (H + "FDP { faceDefTables [ FaceDefMesh { } ] }", "FaceDefMesh", "needs a FaceDefTables node"),
    (H + "Group { children [ NULL ] }", "NULL", "NULL is not allowed here"),
    (H + "Group { } }", "} }", "expected a node"),  # the second '}' (see below)
    (H + "PROTO P [ field SFFloat a 1 ] { Transform { translation IS a } }", "a }", "IS 'a': PROTO field is SFFloat"),
    (H + "Transform { translation IS a }", "IS", "IS is only allowed inside a PROTO body"),
    (H + "PROTO Group [ ] { Group { } }", "Group [", "redefines a built-in node type"),
    # D10: fapID outside 1..68 at the value
    (H + "FaceDefTables {\n  fapID 69\n}", "69", "fapID 69 is outside 1..68"),
    (H + "FaceDefTables { fapID 0 }", "0 }", "fapID 0 is outside 1..68"),
    # D8: FIT ranges at the field value, item numbers 1-based
    (H + "FIT { numeratorTerms [ 11 ] }", "[ 11", "numeratorTerms item 1 = 11 is outside 0..10"),
    (H + "FIT { FAPs [ 3 4 -1 69 ] }", "[ 3", "FAPs item 4 = 69 is outside -1..68"),
    (H + "FIT { Graph [ -1 ] }", "[ -1", "Graph item 1 = -1 is outside 0..68"),
    (H + "FIT { numeratorImpulse [ 1024 ] }", "[ 1024", "numeratorImpulse item 1 = 1024 is outside 0..1023"),
    # D10: viseme / expression selects, blend, intensities
    (H + "Viseme { viseme_select1 15 }", "15", "viseme_select1 15 is outside 0..14"),
    (H + "Viseme { viseme_blend 64 }", "64", "viseme_blend 64 is outside 0..63"),
    (H + "Expression { expression_select2 7 }", "7", "expression_select2 7 is outside 0..6"),
    (H + "FAP { open_jaw 1.5 }", "1.5", "expected an integer"),
]


@pytest.mark.parametrize("text,needle,msg", CASES, ids=[c[2][:40] for c in CASES])
def test_positioned_errors(text, needle, msg):
    e = err(text)
    assert msg in e.msg
    expected = at(text, needle) if needle else at(text + "\0", "\0")
    if needle == "} }":
        expected = at(text, needle, delta=2)
    if needle == "" and text.endswith("\n"):
        expected = at(text + "\0", "\0")
    assert pos(e) == expected, (e.msg, pos(e), expected)
    # the snippet line and caret are shown
    assert "\n" in str(e) and "^" in str(e)


def test_d10_message_format():
    text = H + "\n" * 86 + "FaceDefTables { fapID 69 }"
    e = err(text)
    line, col = at(text, "69")
    assert str(e).splitlines()[0] == f"face.wrl:{line}:{col}: fapID 69 is outside 1..68"


def test_d17_strict_bifs_refuses_aliases():
    text = H + "FAP {\n  raise_b_lip_lm 40\n}"
    e = err(text, strict_bifs=True)
    assert e.msg == "unknown FAP field 'raise_b_lip_lm' (BIFS name: lower_b_lip_lm)"
    assert pos(e) == at(text, "raise_b_lip_lm")
    e = err(H + "FDP { textureCoords NULL }", strict_bifs=True)
    assert "BIFS name: textureCoord" in e.msg
    # stretch_l_corner is the GPAC name of FAP 6: accepted even in strict mode
    assert parse(H + "FAP { stretch_l_corner 3 }", strict_bifs=True).roots[0]["stretch_l_corner"] == 3


def test_other_vrml_header_refused():
    with pytest.raises(UnsupportedError, match="only VRML97"):
        parse("#VRML V1.0 ascii\nSeparator { }", "old.wrl")


def test_bt_top_level_command_refused():
    text = "OrderedGroup { }\nREPLACE X.y BY 3"
    e = err(text)
    assert "unsupported BT command 'REPLACE'" in e.msg and pos(e) == at(text, "REPLACE")


# --- limits -------------------------------------------------------------------------------------------------
def test_depth_limit():
    text = H + "Group { children [ " * 30 + "] } " * 30
    e = err(text, LimitError, limits=Limits(max_depth=10))
    assert "max_depth=10" in e.msg and pos(e) == at(text, "Group", nth=10)
    # the default cap holds without a Python RecursionError for absurd nesting
    deep = H + "Group { children [ " * 100_000
    e = err(deep, LimitError)
    assert "max_depth" in e.msg


def test_node_count_limit():
    text = H + "Group { } " * 20
    e = err(text, LimitError, limits=Limits(max_nodes=5))
    assert "max_nodes=5" in e.msg and pos(e) == at(text, "Group", nth=5)


def test_instancing_bomb_refused():
    # each level USEs the previous one twice: 2^k expanded nodes from 2k+1 written nodes
    lines = [H, "DEF L0 Shape { }"]
    for k in range(1, 40):
        lines.append(f"DEF L{k} Group {{ children [ USE L{k - 1} USE L{k - 1} ] }}")
    text = "\n".join(lines)
    e = err(text, LimitError)
    assert "max_expanded_nodes" in e.msg
    # 1 + 2*(2^k - 1)... level k expands to 2^(k+1) - 1 nodes; the default limit 5e6 is passed at k = 22
    k = next(k for k in range(40) if 2 ** (k + 1) - 1 > Limits().max_expanded_nodes)
    assert pos(e) == at(text, f"DEF L{k} Group", delta=len(f"DEF L{k} "))


def test_instancing_through_protos_counted():
    text = H + "PROTO Big [ ] { Group { children [ " + "Shape { } " * 50 + "] } }\n" + \
        "DEF G Group { children [ " + "Big { } " * 30 + "] }\n"
    e = err(text, LimitError, limits=Limits(max_expanded_nodes=1000))
    assert "max_expanded_nodes=1000" in e.msg


def test_file_size_limit_before_reading(tmp_path):
    p = tmp_path / "big.wrl"
    p.write_text(H + "Group { }\n" * 1000)
    with pytest.raises(LimitError) as info:
        load(p, limits=Limits(max_bytes=100))
    assert "max_bytes=100" in str(info.value) and str(p) in str(info.value)
    # decompressed size counts for .gz (a gzip bomb)
    g = tmp_path / "bomb.wrl.gz"
    g.write_bytes(gzip.compress((H + " " * 5_000_000).encode()))
    assert g.stat().st_size < 100_000
    with pytest.raises(LimitError, match="decompressed"):
        load(g, limits=Limits(max_bytes=1_000_000))


def test_invalid_utf8_byte_offset(tmp_path):
    p = tmp_path / "bad.wrl"
    data = (H + 'WorldInfo { title "caf').encode() + b"\xe9" + b'" }'
    p.write_bytes(data)
    with pytest.raises(ParseError) as info:
        load(p)
    bad = data.index(b"\xe9")
    assert info.value.byte_offset == bad
    assert f":@{bad}:" in str(info.value)


def test_binary_inputs_unsupported(tmp_path):
    p = tmp_path / "x.mp4"
    p.write_bytes(b"\x00\x00\x00\x18ftypisom" + b"\x00" * 40)
    with pytest.raises(UnsupportedError, match="binary BIFS"):
        load(p)
    q = tmp_path / "x.xmt"
    q.write_text('<?xml version="1.0"?>\n<XMT-A></XMT-A>')
    with pytest.raises(UnsupportedError, match="XMT"):
        load(q)


def test_corrupt_gzip(tmp_path):
    p = tmp_path / "x.wrl.gz"
    p.write_bytes(gzip.compress((H + "Group { }").encode())[:-6])
    with pytest.raises(ParseError, match="gzip"):
        load(p)


def test_all_errors_are_mpeg4fa_errors():
    for text, _needle, _msg in CASES:
        with pytest.raises(Mpeg4faError):
            parse(text)


@pytest.mark.parametrize("value", ["1" * 5000, "0x" + "f" * 5000, "-" + "0" * 20 + "1" * 11])
def test_huge_integer_literals(value):
    """int() refuses > 4300 digits (a ValueError): the reader must turn it into a positioned error."""
    for text in (H + "IndexedFaceSet { coordIndex [ 0 " + value + " ] }", H + "Switch { whichChoice " + value + " }"):
        e = err(text)
        assert "32-bit range" in e.msg and len(e.msg) < 200 and pos(e) == at(text, value)


def test_leading_zeros_integer_ok():
    assert parse(H + "Switch { whichChoice -0000000000000000000007 }").roots[0]["whichChoice"] == -7


def test_limits_validated():
    from mpeg4fa.errors import ValidationError

    with pytest.raises(ValidationError, match="max_depth"):
        Limits(max_depth=0)


def test_parse_bytes_utf8():
    assert parse((H + 'WorldInfo { title "café" }').encode()).roots[0]["title"] == "café"
    data = (H + "Group { }").encode() + b"\xff"
    with pytest.raises(ParseError) as info:
        parse(data, "x.wrl")
    assert info.value.byte_offset == len(data) - 1


def test_def_name_with_dot_refused():
    text = H + "DEF Obj.001 Group { }"
    e = err(text)
    assert "'.' is not allowed" in e.msg and pos(e) == at(text, "Obj.001")


def test_d10_range_through_proto_is():
    from mpeg4fa.scene import expand_protos

    text = H + "PROTO T [ field SFInt32 f 3 ] { FaceDefTables { fapID IS f } }\nT { }\nT {\n  f 70 }\n"
    s = parse(text, "face.wrl")  # the instance value is only known to be a fapID once expanded
    with pytest.raises(ParseError) as info:
        expand_protos(s)
    assert "fapID 70 is outside 1..68" in info.value.msg
    assert (info.value.lineno, info.value.colno) == at(text, "70")
    ok = expand_protos(parse(text.replace("70", "68")))
    assert [r["fapID"] for r in ok.roots] == [3, 68]
