"""Negative cases: inputs that must be refused, with the error class and position (``expected_error.toml``)."""

from __future__ import annotations

from .build import ErrCase, fp, one_face, shapes, strip, stream
from .cases_core import head_rig, line_table
from .emit import fap_bytes, scene_text
from .model import FapNode, Mesh, MeshEntry, Shape, Table, Xf, XfEntry

CASES: list[ErrCase] = []


def err(*a, **k) -> ErrCase:
    c = ErrCase(*a, **k)
    CASES.append(c)
    return c


OK_STREAM = stream(25, [(0, {3: 100, 4: 50}), (1, {4: -20})])


def mesh_scene(borders, indices, displacements, n_points: int = 4):
    m = Mesh("Lip", [(float(i), 0.0, 0.0) for i in range(n_points)], [[0, 1, 2]])
    return one_face([Table(4, meshes=[MeshEntry(m, borders, indices, displacements)])], shapes(m))


# --------------------------------------------------------------------------------------------- D2 (scene)
err("d02_err_borders_not_increasing", "D2", "intervalBorders [0 50 50]: not strictly increasing",
    mesh_scene([0, 50, 50], [0], [(0, 1, 0), (0, 1, 0)]), OK_STREAM, "ValidationError", "scene.wrl",
    ("intervalBorders [", 0, 16), contains="strictly increasing")
err("d02_err_borders_no_zero", "D2", "intervalBorders [10 50 90]: no 0",
    mesh_scene([10, 50, 90], [0], [(0, 1, 0), (0, 1, 0)]), OK_STREAM, "ValidationError", "scene.wrl",
    ("intervalBorders [", 0, 16), contains="exactly one 0")
err("d02_err_displacement_count", "D2", "5 displacements for K×(N−1) = 2×3 = 6",
    mesh_scene([-100, 0, 50, 200], [1, 2], [(0, 1, 0)] * 5), OK_STREAM, "ValidationError", "scene.wrl",
    ("displacements [", 0, 14), contains="2×3 = 6")
err("d02_err_coordindex_repeat", "D2", "coordIndex [1 1] repeats a vertex",
    mesh_scene([0, 100], [1, 1], [(0, 1, 0)] * 2), OK_STREAM, "ValidationError", "scene.wrl",
    ("coordIndex [ 1 1 ]", 0, 11), contains="repeats vertex 1")
err("d02_err_coordindex_range", "D2", "coordIndex [5] on a Coordinate of 4 points",
    mesh_scene([0, 100], [5], [(0, 1, 0)]), OK_STREAM, "ValidationError", "scene.wrl",
    ("coordIndex [ 5 ]", 0, 11), contains="outside 0..3")

m = Mesh("Lip", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2]])
unreachable = one_face([Table(4, meshes=[MeshEntry(m, [0, 100], [0], [(0, 1, 0)])])], shapes(strip("Other", 2)))
err("d02_err_mesh_unreachable", "D2", "FaceDefMesh target not reachable from faceSceneGraph",
    unreachable, OK_STREAM, "ValidationError", "scene.wrl", ("faceSceneGraphNode DEF Lip", 0, 19))

h, n = head_rig()
txt = scene_text(one_face([Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 1))]),
                           Table(4, meshes=[MeshEntry(n, [0, 100], [0], [(0, 1, 0)])])], [h]))
txt = txt.replace("faceSceneGraphNode USE Nose", "faceSceneGraphNode USE Head")
err("d02_err_mesh_target_transform", "D2", "FaceDefMesh.faceSceneGraphNode is a Transform, not an IndexedFaceSet",
    txt, OK_STREAM, "ValidationError", "scene.wrl", ("faceSceneGraphNode USE Head", 0, 19))

# --------------------------------------------------------------------------------------------- D4 (scene)
h, n = head_rig()
err("d04_err_fieldid", "D4", "fieldId 4 is not 1, 2 or 3",
    one_face([Table(49, xforms=[XfEntry(h, 4, rotation_def=(0, 1, 0, 1))])], [h]), OK_STREAM,
    "ValidationError", "scene.wrl", ("fieldId 4", 0, 8), contains="fieldId")
h, n = head_rig()
err("d04_err_zero_axis", "D4", "rotationDef with a zero axis and a non-zero angle",
    one_face([Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 0, 0, 1))])], [h]), OK_STREAM,
    "ValidationError", "scene.wrl", ("rotationDef 0 0 0 1", 0, 12), contains="axis")
h, n = head_rig()
txt = scene_text(one_face([Table(4, meshes=[MeshEntry(n, [0, 100], [0], [(0, 1, 0)])]),
                           Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 1))])], [h], graph_first=True))
txt = txt.replace("faceSceneGraphNode USE Head", "faceSceneGraphNode USE Nose")
err("d04_err_target_not_transform", "D4", "FaceDefTransform.faceSceneGraphNode is an IndexedFaceSet",
    txt, OK_STREAM, "ValidationError", "scene.wrl", ("faceSceneGraphNode USE Nose", 1, 19))

# --------------------------------------------------------------------------------------------- D1 / D12
m = strip("Skin", 2)
err("d01_err_es0_negative", "D1", "+x to the face's right: ES0 = −69 (positioned at point 3.5, fdp_index 18)",
    one_face([line_table(37, m, 0, (1, 0, 0))], shapes(m), fp(p3_5=(-34.5, 100.0, 18.0), p3_6=(34.5, 100.0, 18.0))),
    OK_STREAM, "ValidationError", "scene.wrl", ("-34.5 100 18,", 0, 0), contains="ES0")
m = strip("Skin", 2)
err("d01_err_irisd0_zero", "D1", "3.1.y = 3.3.y: IRISD0 = 0 (positioned at point 3.1, fdp_index 14)",
    one_face([line_table(19, m, 0, (0, -1, 0))], shapes(m), fp(p3_1=(34.5, 92.0, 20.0))),
    stream(25, [(0, {19: 10})]), "ValidationError", "scene.wrl", ("34.5 92 20,", 0, 0), contains="IRISD0")
m = strip("Skin", 2)
err("d12_err_60_points", "D12", "60 feature points: 9.15 (fdp_index 67) is missing (D1 error)",
    one_face([line_table(3, m, 0, (0, -1, 0))], shapes(m), fp(60)), OK_STREAM, "ValidationError", "scene.wrl",
    ("featurePointsCoord Coordinate { point [", 0, 38), contains="9.15")
m = strip("Skin", 2)
err("d12_err_85_points", "D12", "more than 84 feature points", one_face([line_table(3, m, 0, (0, -1, 0))], shapes(m),
                                                                         fp(84) + [(7.0, 7.0, 7.0)]),
    OK_STREAM, "ValidationError", "scene.wrl", ("featurePointsCoord Coordinate { point [", 0, 38), contains="84")

# --------------------------------------------------------------------------------------------- D8, D9, D10, D17 (scene)
m = strip("Chin", 2)
err("d08_err_fit_terms", "D8", "FIT numeratorTerms item 11 is outside 0..10",
    one_face([line_table(3, m, 0, (0, -1, 0))], shapes(m), face_extra="fit FIT { numeratorTerms [ 11 ] }"),
    OK_STREAM, "ParseError", "scene.wrl", ("numeratorTerms [ 11", 0, 15), contains="0..10")
m = strip("Chin", 2)
err("d08_err_fit_option", "D8", "fit=error refuses a scene with FIT",
    one_face([line_table(3, m, 0, (0, -1, 0))], shapes(m), face_extra="fit FIT { FAPs [ 3 4 -1 ] Graph [ 3 4 ] }"),
    OK_STREAM, "ValidationError", "scene.wrl", ("fit FIT", 0, 4), options={"fit": "error"}, covers=["opt:fit"])
err("d09_err_vrml1", "D9", "a #VRML V1.0 header is refused", "#VRML V1.0 ascii\nSeparator { }\n", OK_STREAM,
    "UnsupportedError", "scene.wrl", None, contains="V1.0")
m = strip("Chin", 2)
err("d10_err_fapid_69", "D10", "fapID 69 is outside 1..68",
    one_face([line_table(69, m, 0, (0, -1, 0))], shapes(m)), OK_STREAM, "ParseError", "scene.wrl",
    ("fapID 69", 0, 6), contains="1..68")
m = strip("Chin", 2)
txt = scene_text(one_face([line_table(4, m, 0, (0, -0.5, 0))], shapes(m))).replace("0 -0.5 0", "0 nan 0", 1)
err("d10_err_nan_scene", "D10", "a non-finite number in a scene", txt, OK_STREAM, "ParseError", "scene.wrl",
    ("nan", 0, 0), contains="finite")


def strict_scene():
    m = Mesh("Lips", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2]])
    sc = one_face([line_table(10, m, 0, (0, 0.001, 0))], shapes(m),
                  fap_node=FapNode({10: 40}, names={10: "raise_b_lip_lm"}))
    sc.bifs = True  # strict_bifs also refuses the IndexedFaceSet form of faceSceneGraphNode (D18)
    return sc


err("d17_err_strict_bifs", "D17", "strict_bifs=True: the alias raise_b_lip_lm is an unknown FAP field",
    strict_scene(), None, "ParseError", "scene.wrl", ("raise_b_lip_lm 40", 0, 0), options={"strict_bifs": True},
    covers=["opt:strict_bifs"], contains="raise_b_lip_lm")
m = Mesh("Lips", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2]])
err("d10_err_viseme_node_select", "D10", "Viseme node viseme_select1 = 15 is outside 0..14",
    one_face([line_table(10, m, 0, (0, 0.001, 0))], shapes(m), fap_node=FapNode(viseme=(15, 0, 10, 0))), None,
    "ParseError", "scene.wrl", ("viseme_select1 15", 0, 15), contains="0..14")

# --------------------------------------------------------------------------------------------- D10, D14 (stream)
def fap_model():
    m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
    return one_face([line_table(3, m, 0, (0, -0.001, 0)), line_table(4, m, 1, (0, -0.001, 0)),
                     Table(1, 2, meshes=[MeshEntry(m, [0, 63], [2], [(0, 0.01, 0)])])], shapes(m))


def fap_text(records, **dialect) -> str:
    return fap_bytes(stream(25, records, **dialect)).decode("utf-8")


GOOD = [(0, {3: 100, 4: 777}), (1, {4: -20}), (2, {3: 300}, (2, 0, 40, 0))]
BASE_TXT = fap_text(GOOD)
MASK_LINE = 2 + 2 * 1          # record 1's mask line (header is line 1)


def sub(old: str, new: str, nth_line: int | None = None) -> str:
    if nth_line is None:
        assert old in BASE_TXT
        return BASE_TXT.replace(old, new, 1)
    lines = BASE_TXT.split("\n")
    lines[nth_line - 1] = lines[nth_line - 1].replace(old, new, 1) if old else new
    return "\n".join(lines)


def stream_err(name, title, text, error, at, contains="", options=None, line_col=None, covers=None):
    err(name, "D14" if name.startswith("d14") else "D10", title, fap_model(), text.encode("latin-1"), error,
        "stream.fap", at, options=options or {}, contains=contains, line_col=line_col, covers=covers or [])


stream_err("d10_err_nan_value", "FAP 4 value 'nan' is not a finite number", sub("777", "nan"), "ParseError",
           ("nan", 0, 0), "finite")
stream_err("d10_err_inf_value", "FAP 4 value 'inf' is not a finite number", sub("777", "-inf"), "ParseError",
           ("-inf", 0, 0), "finite")
stream_err("d10_err_overflow_value", "a literal that overflows float64", sub("777", "1e999"), "ParseError",
           ("1e999", 0, 0), "finite")
stream_err("d10_err_beyond_limit", "FAP 3 = 8000 is beyond the bitstream limit 7440", sub("100", "8000"),
           "ParseError", ("8000", 0, 0), "7440")
stream_err("d10_err_strict_range", "range_check=strict: FAP 3 = 5000 outside 0..4320 is an error", sub("100", "5000"),
           "ParseError", ("5000", 0, 0), "4320", options={"range_check": "strict"}, covers=["opt:range_check"])
stream_err("d10_err_viseme_select", "viseme_select1 = 15 is outside 0..14",
           sub("\n2 2 0 40 0 300", "\n2 15 0 40 0 300"),
           "ParseError", ("15 0 40 0", 0, 0), "0..14")
stream_err("d10_err_blend", "viseme_blend = 64 is outside 0..63", sub("\n2 2 0 40 0 300", "\n2 2 0 64 0 300"),
           "ParseError", ("64 0 300", 0, 0), "0..63")
stream_err("d10_err_flag", "viseme_def = 2 is not 0/1", sub("\n2 2 0 40 0 300", "\n2 2 0 40 2 300"),
           "ParseError", ("40 2 300", 0, 3))
stream_err("d10_err_select_not_integer", "viseme_select1 = 1.5 is not an integer",
           sub("\n2 2 0 40 0 300", "\n2 1.5 0 40 0 300"),
           "ParseError", ("1.5 0 40", 0, 0))
stream_err("d14_err_packed_fap1", "the legacy packed FAP 1 token (old Xface) is not supported",
           sub("\n2 2 0 40 0 300", "\n2 111250 300"), "ParseError", ("111250", 0, 0), "xface")
mask = BASE_TXT.split("\n")[MASK_LINE - 1]
stream_err("d14_err_mask_token", "a mask token other than 0/1", sub(mask, "0 0 0 2" + mask[7:], MASK_LINE),
           "ParseError", None, line_col=(MASK_LINE, 7))
stream_err("d14_err_mask_67", "a mask line of 67 tokens (position: end of the line)", sub(mask, mask[:-2], MASK_LINE),
           "ParseError", None, line_col=(MASK_LINE, 2 * 67), contains="68")
stream_err("d14_err_mask_70", "a mask line of 70 tokens", sub(mask, mask + " 0 0", MASK_LINE), "ParseError", None,
           line_col=(MASK_LINE, 1 + 2 * 69))
stream_err("d14_err_mask69_not_zero", "a 69th mask token other than 0 (strict reader)",
           sub(mask, mask + " 1", MASK_LINE),
           "ParseError", None, line_col=(MASK_LINE, 1 + 2 * 68))
stream_err("d14_err_value_extra", "a value line with a token more than the mask says", sub("1 -20", "1 -20 5"),
           "ParseError", ("1 -20 5", 0, 6))
stream_err("d14_err_value_missing", "a value line with a token less than the mask says (position: end of the line)",
           sub("0 100 777", "0 100"), "ParseError", None, line_col=(3, 6))
stream_err("d14_err_repeated_frame", "frame numbers 0, 1, 1", sub("\n2 2 0 40 0 300", "\n1 2 0 40 0 300"), "ParseError",
           ("\n1 2 0 40", 0, 1))
stream_err("d14_err_decreasing_frame", "frame numbers 0, 1, 0", sub("\n2 2 0 40 0 300", "\n0 2 0 40 0 300"),
           "ParseError",
           ("\n0 2 0 40", 0, 1))
stream_err("d14_err_negative_frame", "a negative frame number", sub("\n1 -20", "\n-1 -20"), "ParseError",
           ("-1 -20", 0, 0))
stream_err("d14_err_fraction_frame", "a frame number with a fraction", sub("\n1 -20", "\n1.5 -20"), "ParseError",
           ("1.5 -20", 0, 0))
stream_err("d14_err_bap_version", "version 3.1 is an ASCII BAP file", sub("2.1 conformance", "3.1 conformance"),
           "UnsupportedError", None, contains="bap")
stream_err("d14_err_fps_zero", "frame rate 0", sub("conformance 25 3", "conformance 0 3"), "ParseError",
           ("conformance 0", 0, 12))
stream_err("d14_err_header_short", "a header of 3 tokens (position: end of the line)",
           sub("2.1 conformance 25 3", "2.1 25 3"), "ParseError", None, line_col=(1, 9))
stream_err("d14_err_truncated_record", "a mask line without a value line (strict reader)",
           BASE_TXT + mask + "\n", "ParseError", None, line_col=(8, 1))
stream_err("d14_err_bad_token", "a value that is not a number", sub("777", "7x7"), "ParseError", ("7x7", 0, 0))

# --------------------------------------------------------------------------------------------- more
m = strip("Skin", 2)
err("d12_err_no_points", "D12", "no featurePointsCoord (0 points) with a length-FAPU table: D1 error",
    one_face([line_table(3, m, 0, (0, -1, 0))], shapes(m), None), OK_STREAM, "ValidationError", "scene.wrl", None,
    contains="MNS0")
err("d02_err_coordindex_minus1", "D2", "coordIndex with −1",
    mesh_scene([0, 100], [0, -1], [(0, 1, 0)] * 2), OK_STREAM, "ValidationError", "scene.wrl",
    ("coordIndex [ 0 -1 ]", 0, 11))
stream_err("d10_err_expression_select", "expression_select1 = 7 is outside 0..6",
           fap_text([(0, {}, None, (7, 10, 0, 0, 0, 0))]), "ParseError", ("\n0 7 10", 0, 3), "0..6")
stream_err("d10_err_head_pitch_limit", "FAP 48 head_pitch beyond ±316200 AU (= documented range = limit)",
           fap_text([(0, {48: 316201})]), "ParseError", ("316201", 0, 0), "316200")
stream_err("d10_err_intensity", "expression_intensity1 = 64 is outside 0..63",
           fap_text([(0, {}, None, (1, 64, 0, 0, 0, 0))]), "ParseError", ("\n0 1 64", 0, 5), "0..63")
err("d09_err_xmt", "D9", "an XMT (XML) scene is refused as unsupported",
    '<?xml version="1.0" encoding="UTF-8"?>\n<XMT-A><Body><Replace><Scene/></Replace></Body></XMT-A>\n', OK_STREAM,
    "UnsupportedError", "scene.wrl", None, contains="XMT")
err("d09_err_binary_bifs", "D9", "a binary (MP4 / BIFS) scene is refused as unsupported",
    b"\x00\x00\x00\x18ftypmp42\x00\x00\x00\x00mp42isom" + bytes(range(32)), OK_STREAM, "UnsupportedError",
    "scene.wrl", None, contains="binary")
m = strip("Chin", 2)
err("d08_err_fit_evaluate", "D8", "fit='evaluate' is reserved and refused until the FIT rule is confirmed",
    one_face([line_table(3, m, 0, (0, -1, 0))], shapes(m), face_extra="fit FIT { FAPs [ 3 4 -1 ] Graph [ 3 4 ] }"),
    OK_STREAM, "ValidationError", "scene.wrl", None, options={"fit": "evaluate"}, covers=["opt:fit"],
    contains="evaluate")
stream_err("d14_err_fap1_three_values", "FAP 1 masked with 3 values (neither the 4-value nor the 1-value layout)",
           sub("\n2 2 0 40 0 300", "\n2 2 0 40 300"), "ParseError", None, contains="FAP 1")
