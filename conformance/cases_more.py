"""Positive cases for D6–D17, the FAP groups, every face-node field, the .fap dialects and long streams."""

from __future__ import annotations

import dataclasses
import math

from .build import IRISD, MNS, Case, fp, one_face, shapes, strip, stream, tri
from .cases_core import line_table
from .reference import UNITS
from .model import Face, FapNode, Group, Mesh, MeshEntry, Record, Scene, Shape, Table, Xf, XfEntry

CASES: list[Case] = []


def case(*a, **k) -> Case:
    c = Case(*a, **k)
    CASES.append(c)
    return c


# ------------------------------------------------------------------------------------------------ D6
D6_RECORDS = [(0, {3: 100}), (1, {}), (2, {19: 300}), (4, {3: 400})]
D6_WANT = {"hold": ([100, 100, 100, 400], [0, 0, 300, 300]),
           "zero": ([100, 0, 0, 400], [0, 0, 300, 0]),
           "interpolate": ([100, 175, 250, 400], [300, 300, 300, 300])}
for policy, (w3, w19) in D6_WANT.items():
    m = strip("Skin", 2)
    case(f"d06_unmasked_{policy}", "D6", f"D6 worked example, unmasked={policy} (frames 0, 1, 2, 4 at 25 fps)",
         one_face([line_table(3, m, 0, (0, -1, 0)), line_table(19, m, 1, (0, -1, 0))], shapes(m)),
         stream(25, D6_RECORDS), options={"unmasked": policy}, covers=["D6", "opt:unmasked", "fap:frame_gaps"],
         hand=[(0, i, 0, (0.0, -w3[i] * MNS, 0.0)) for i in range(4)]
         + [(0, i, 1, (1.0, -w19[i] * IRISD, 0.0)) for i in range(4)])

m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
case("d06_highlevel_interpolate_holds", "D6", "unmasked=interpolate acts as hold for FAP 1 and FAP 2",
     one_face([Table(1, 3, meshes=[MeshEntry(m, [0, 63], [1], [(0, 0.01, 0)])]),
               Table(2, 2, meshes=[MeshEntry(m, [0, 63], [2], [(0, 0, 0.01)])]),
               line_table(4, m, 3, (0, 0.001, 0))], shapes(m)),
     stream(25, [(0, {4: 0}, (3, 0, 63, 0), (2, 10, 0, 0, 0, 0)), (1, {}),
                 (3, {4: 1024}, (0, 3, 63, 0), (2, 50, 0, 0, 0, 0))]),
     options={"unmasked": "interpolate"}, covers=["D6", "opt:unmasked"],
     hand=[(0, 1, 1, (1.0, 0.63, 0.0)), (0, 1, 2, (2.0, 0.0, 0.1)), (0, 1, 3, (3.0, 0.01, 0.0)),
           (0, 2, 1, (1.0, 0.0, 0.0))])

# ------------------------------------------------------------------------------------------------ D7
D7_FAPS = (4, 6, 7, 51, 53, 54)
for mirror, filled in ((False, ()), (True, (7, 51, 53, 54)), ("lr", (7,)), ("io", (51, 53))):
    m = Mesh("Lips", [(float(i), 0.0, 0.0) for i in range(6)], [[0, 1, 2], [3, 4, 5]])
    tables = [line_table(f, m, i, (0, 0.001 * (i + 1), 0)) for i, f in enumerate(D7_FAPS)]
    tag = {False: "off", True: "on"}.get(mirror, mirror)
    case(f"d07_mirror_{tag}", "D7", f"D7 worked example, mirror={mirror!r}: FAP 6 = 120, FAP 4 = −50 every frame",
         one_face(tables, shapes(m)), stream(25, [(i, {6: 120, 4: -50}) for i in range(3)]),
         options={"mirror": mirror}, covers=["D7", "opt:mirror"],
         hand=[(0, 0, 2, (2.0, 0.003 * 120 * (1 if 7 in filled else 0) * 50 / 1024, 0.0)),
               (0, 0, 3, (3.0, 0.004 * -50 * (1 if 51 in filled else 0) * 30 / 1024, 0.0)),
               (0, 0, 4, (4.0, 0.005 * 120 * (1 if 53 in filled else 0) * 50 / 1024, 0.0)),
               (0, 0, 5, (5.0, 0.006 * 120 * (1 if 54 in filled else 0) * 50 / 1024, 0.0))])

# ------------------------------------------------------------------------------------------------ D8
m = strip("Chin", 2)
FIT = ("fit FIT { FAPs [ 3 4 -1 ] Graph [ 3 4 ] numeratorExp [ 1 ] denominatorExp [ 0 ] numeratorImpulse [ 0 ] "
       "numeratorTerms [ 1 ] denominatorTerms [ 1 ] numeratorCoefs [ 0.5 ] denominatorCoefs [ 1 ] }")
case("d08_fit_ignored", "D8", "a Face with FIT decodes as without it (fit=ignore, warning only)",
     one_face([line_table(3, m, 0, (0, -0.01, 0)), line_table(4, m, 1, (0, -0.01, 0))], shapes(m), face_extra=FIT),
     stream(25, [(0, {3: 200}), (1, {})]), options={"fit": "ignore"},
     covers=["D8", "opt:fit", "field:Face.fit"], hand=[(0, 0, 1, (1.0, 0.0, 0.0))])

# ------------------------------------------------------------------------------------------------ D9
jaw = Mesh("Jaw", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
case("d09_worked_def_inline", "D9", "D9 worked example: IndexedFaceSet DEF'd in the table, USE'd under a Transform",
     one_face([Table(3, meshes=[MeshEntry(jaw, [0, 1000], [0], [(0, -0.001, 0)])])],
              [Xf(None, [Shape(jaw)], translation=(0, 1, 0))]),
     stream(25, [(0, {3: 512})]), covers=["D9", "use:def_in_table", "field:FaceDefMesh.faceSceneGraphNode",
                                          "field:FaceDefMesh.intervalBorders"],
     hand=[(0, 0, 0, (0.0, 0.985, 0.0)), (0, 0, 1, (1.0, 1.0, 0.0)), (0, 0, 2, (0.0, 2.0, 0.0))])

jaw = Mesh("Jaw", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
case("d09_graph_first", "D9", "faceSceneGraph written before faceDefTables: the tables USE the graph's DEFs",
     one_face([Table(3, meshes=[MeshEntry(jaw, [0, 1000], [0], [(0, -0.001, 0)])])],
              [Xf(None, [Shape(jaw)], translation=(0, 1, 0))], graph_first=True),
     stream(25, [(0, {3: 512})]), covers=["D9", "use:def_in_graph"], hand=[(0, 0, 0, (0.0, 0.985, 0.0))])

inner_m = strip("Lid", 3)
inner = Xf("Inner", [Shape(inner_m)], translation=(0.5, 0, 0), rotation=(0, 0, 1, math.pi / 2), scale=(2, 2, 2))
middle = Xf("Middle", [inner], translation=(0, 3, 0), rotation=(1, 0, 0, 0.4), center=(0, 1, 1))
outer = Xf("Outer", [middle, Shape(tri("Base"))], translation=(1, 2, 3), scale=(1, 0.5, 2))
case("d09_nested_transforms", "D9", "three nested Transforms (T, R, S, center) with a deformed mesh inside",
     one_face([line_table(19, inner_m, 4, (0, -0.5, 0.25))], [outer]),
     stream(25, [(0, {19: 0}), (1, {19: 512}), (2, {19: -300})]), covers=["D9", "xf:nested", "xf:center"])

m = strip("Cheek", 3)
so = Xf("Oriented", [Shape(m)], rotation=(0, 1, 0, 0.7), scale=(3, 1, 0.5), scale_orientation=(0, 0, 1, 0.6),
        center=(1, 0.5, -2), translation=(-1, 0, 4))
case("d09_scale_orientation", "D9", "Transform with center, scaleOrientation and non-uniform scale (static)",
     one_face([line_table(39, m, 1, (1, 0, 0))], [so]), stream(25, [(0, {39: 0}), (1, {39: 500})]),
     covers=["D9", "xf:scaleOrientation", "xf:center"])

m = strip("Eyelid", 3)
left = Xf("LeftEye", [Shape(m)], translation=(30, 100, 0))
right = Xf("RightEye", [Shape(m)], translation=(-30, 100, 0), scale=(-1, 1, 1))
case("d09_use_two_chains", "D9", "an IndexedFaceSet USE'd under two Transform chains: two instances share "
     "the deformed local points",
     one_face([line_table(19, m, 5, (0, -1, 0))], [left, right]), stream(25, [(0, {19: 512}), (1, {19: 1024})]),
     covers=["D9", "use:shared_mesh"])

m = strip("Eyelid", 3)
pivot = Xf("EyePivot", [Shape(m)], center=(1, 0.5, 0))
left = Xf("LeftEye", [pivot], translation=(30, 100, 0))
right = Xf("RightEye", [pivot], translation=(-30, 100, 0))
case("d09_use_animated_transform", "D9", "a driven Transform USE'd under two parents: both instances follow it",
     one_face([Table(23, xforms=[XfEntry(pivot, 1, rotation_def=(0, 1, 0, 1))])], [left, right]),
     stream(25, [(0, {23: 50000}), (1, {23: -30000})]), covers=["D9", "D4", "use:shared_transform"])

m = strip("Skin", 2)
sc = one_face([line_table(3, m, 0, (0, -0.01, 0))], shapes(m))
sc.wrap = Xf(None, translation=(100, 200, 300), rotation=(0, 1, 0, 1.0), scale=(5, 5, 5))
case("d09_above_face_ignored", "D9", "Transforms above the Face node are ignored (output in the Face frame)",
     sc, stream(25, [(0, {3: 1024})]), covers=["D9"], hand=[(0, 0, 0, (0.0, -0.3, 0.0))])


def two_faces() -> Scene:
    ma, mb = strip("SkinA", 2), strip("SkinB", 2, y=5)
    fa = Face(fp(), [line_table(3, ma, 0, (0, -0.01, 0))], shapes(ma), def_name="Alice")
    fb = Face(fp(), [line_table(3, mb, 1, (0, 0, 0.01))], shapes(mb), def_name="Bob")
    return Scene([fa, fb])


case("d09_first_face", "D9", "several Face nodes: the first in document order is decoded",
     two_faces(), stream(25, [(0, {3: 1024})]), covers=["D9", "opt:face"], hand=[(0, 0, 0, (0.0, -0.3, 0.0))])
case("d09_face_option", "D9", "option face selects a Face by DEF name",
     two_faces(), stream(25, [(0, {3: 1024})]), options={"face": "Bob"}, covers=["D9", "opt:face"],
     hand=[(0, 0, 1, (1.0, 5.0, 0.3))])

m = Mesh("Poly", [(0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (3.0, 1.0, 0.0), (1.0, 2.0, 0.0), (-1.0, 1.0, 0.0),
                  (5.0, 5.0, 5.0)], [[0, 1, 2, 3, 4], [1, 5, 2]], extra="solid FALSE ccw TRUE creaseAngle 0.5")
g = Group([Shape(m, material=True), Group([Shape(tri("Flap"))])])
case("d09_group_fan", "D9", "Group nodes, a Material, and fan triangulation of a pentagon",
     one_face([line_table(61, m, 2, (1, 0, 0))], [g]), stream(25, [(0, {61: 200})]), covers=["D9", "npz:faces"])

m = strip("Skin", 3)
case("d09_bt_scene", "D9", "the same kind of scene as BT text (no #VRML header), scene_format=auto",
     Scene([Face(fp(), [line_table(4, m, 2, (0, -0.002, 0.001))], [Xf(None, [Shape(m)], translation=(0, 0, 1))])],
           fmt="bt"),
     stream(25, [(0, {4: 300}), (1, {4: -300})]), covers=["D9", "opt:scene_format"])

m = strip("Skin", 3)
case("d09_scene_format_vrml", "D9", "scene_format=vrml given explicitly",
     one_face([line_table(4, m, 2, (0, -0.002, 0.001))], shapes(m)), stream(25, [(0, {4: 300})]),
     options={"scene_format": "vrml"}, covers=["D9", "opt:scene_format"])

# ------------------------------------------------------------------------------------------------ D10
m = strip("Chin", 2)
case("d10_documented_range_warning", "D10", "values outside the documented range but within L_f decode "
     "(FAP 3 = 5000 and −100, warnings)",
     one_face([line_table(3, m, 0, (0, -0.001, 0))], shapes(m)),
     stream(25, [(0, {3: 5000}), (1, {3: -100}), (2, {3: 7440})]), covers=["D10", "opt:range_check"],
     hand=[(0, 0, 0, (0.0, -5000 * MNS * 0.001, 0.0))])
m = strip("Chin", 2)
case("d10_lenient", "D10", "range_check=lenient: FAP 3 = 8000 (beyond L_f = 7440) is a warning and decodes",
     one_face([line_table(3, m, 0, (0, -0.001, 0))], shapes(m)), stream(25, [(0, {3: 8000})]),
     options={"range_check": "lenient"}, covers=["D10", "opt:range_check"],
     hand=[(0, 0, 0, (0.0, -8000 * MNS * 0.001, 0.0))])
m = strip("Chin", 2)
case("d10_strict_in_range", "D10", "range_check=strict accepts values inside the documented ranges",
     one_face([line_table(3, m, 0, (0, -0.001, 0)), line_table(48, m, 1, (0, 0, 1))], shapes(m)),
     stream(25, [(0, {3: 4320, 48: -316200})]), options={"range_check": "strict"}, covers=["D10", "opt:range_check"])

# ------------------------------------------------------------------------------------------------ D11
m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(8)], [[0, 1, 2, 3], [4, 5, 6, 7]])
case("d11_missing_tables", "D11", "worked example: viseme 14 has no table (no effect); FAP 5 and joy without "
     "tables have no effect",
     one_face([Table(1, 1, meshes=[MeshEntry(m, [0, 63], [7], [(0, 0.01, 0)])])], shapes(m)),
     stream(25, [(30, {5: 500}, (14, 1, 50, 0), (1, 60, 0, 0, 0, 0))]), covers=["D11"],
     hand=[(0, 0, 7, (7.0, 0.13, 0.0))])

# ------------------------------------------------------------------------------------------------ D12
m = strip("Skin", 2)
case("d12_68_points", "D12", "68 feature points (2.1 … 9.15): FAPUs computable",
     one_face([line_table(3, m, 0, (0, -0.01, 0)), line_table(63, m, 1, (0, 0.01, 0))], shapes(m), fp(68)),
     stream(25, [(0, {3: 1024, 63: 1024})]), covers=["D12", "D1"],
     hand=[(0, 0, 0, (0.0, -0.3, 0.0)), (0, 0, 1, (1.0, 0.51, 0.0))])

# ------------------------------------------------------------------------------------------------ D16 / fields
m = Mesh("Face", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
case("d16_flags_no_effect", "D16", "worked example: init_face = 1 has no effect; joy is held by D6",
     one_face([Table(2, 1, meshes=[MeshEntry(m, [0, 63], [3], [(0.002, 0.001, 0)])]),
               Table(1, 2, meshes=[MeshEntry(m, [0, 63], [1], [(0, 0.01, 0)])])], shapes(m)),
     stream(25, [(0, {}, (2, 0, 63, 1), (1, 63, 0, 0, 1, 1)), (1, {})]), covers=["D16", "D6"],
     hand=[(0, 0, 3, (3.126, 0.063, 0.0)), (0, 1, 3, (3.126, 0.063, 0.0)), (0, 1, 1, (1.0, 0.63, 0.0))])
m = Mesh("Face", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
case("d16_flags_zero_policy", "D16", "worked example with unmasked=zero: the next frame returns to neutral",
     one_face([Table(2, 1, meshes=[MeshEntry(m, [0, 63], [3], [(0.002, 0.001, 0)])])], shapes(m)),
     stream(25, [(0, {}, None, (1, 63, 0, 0, 1, 0)), (1, {})]), options={"unmasked": "zero"}, covers=["D16", "D6"],
     hand=[(0, 0, 3, (3.126, 0.063, 0.0)), (0, 1, 3, (3.0, 0.0, 0.0))])

m = strip("Skin", 3)
EXTRA_FACE = "ttsSource NULL renderedFace [ Shape { geometry IndexedFaceSet { coord Coordinate { point [ 9 9 9, " \
             "8 9 9, 9 8 9 ] } coordIndex [ 0 1 2 -1 ] } } ]"
EXTRA_FDP = "textureCoord TextureCoordinate { point [ 0 0, 1 0, 1 1, 0 1 ] } useOrthoTexture TRUE"
case("d16_unused_fields", "D16", "Face.ttsSource, Face.renderedFace, FDP.textureCoord, FDP.useOrthoTexture: "
     "parsed, no effect on geometry",
     one_face([line_table(4, m, 0, (0, -0.01, 0))], shapes(m), face_extra=EXTRA_FACE, fdp_extra=EXTRA_FDP),
     stream(25, [(0, {4: 1024})]),
     covers=["D16", "field:Face.ttsSource", "field:Face.renderedFace", "field:FDP.textureCoord",
             "field:FDP.useOrthoTexture", "field:FDP.featurePointsCoord", "field:FDP.faceDefTables",
             "field:FDP.faceSceneGraph", "field:Face.fdp"], hand=[(0, 0, 0, (0.0, -0.3, 0.0))])

# ------------------------------------------------------------------------------------------------ D17


def fapnode_face(node: FapNode) -> Scene:
    m = Mesh("Lips", [(float(i), 0.0, 0.0) for i in range(9)], [[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    tables = [line_table(3, m, 0, (0, -0.001, 0)), line_table(6, m, 1, (0.001, 0, 0)),
              line_table(53, m, 2, (0.001, 0, 0)), line_table(10, m, 3, (0, 0.001, 0)),
              Table(1, 2, meshes=[MeshEntry(m, [0, 63], [4], [(0, 0, 0.01)])]),
              Table(2, 4, meshes=[MeshEntry(m, [0, 63], [5], [(0, 0, -0.01)])]),
              line_table(11, m, 6, (0, 0.001, 0)), line_table(54, m, 7, (-0.001, 0, 0)),
              line_table(59, m, 8, (0, 0.001, 0.001))]
    return one_face(tables, shapes(m), fap_node=node)


case("d17_fap_node_frame", "D17", "a scene FAP node is one static frame (frame 0, time 0); Viseme and Expression "
     "nodes transmit FAP 1/2",
     fapnode_face(FapNode({3: 512, 53: 100}, viseme=(2, 0, 40, 0), expression=(4, 30, 0, 0, 0, 0))), None,
     covers=["D17", "field:Face.fap", "field:FAP.low_level", "field:FAP.viseme", "field:FAP.expression"],
     hand=[(0, 0, 0, (0.0, -0.015, 0.0)), (0, 0, 1, (1.0, 0.0, 0.0)), (0, 0, 2, (2.0 + 100 * 50 / 1024 * 0.001, 0, 0)),
           (0, 0, 4, (4.0, 0.0, 0.4)), (0, 0, 5, (5.0, 0.0, -0.3))])
case("d17_aliases", "D17", "accepted aliases: raise_b_lip_lm/rm → FAP 10/11, stretch_l/r_cornerlip_o → FAP 53/54, "
     "raise_l_cornerlib_o → FAP 59",
     fapnode_face(FapNode({10: 40, 11: -30, 53: 64, 54: 20, 59: 15},
                          names={10: "raise_b_lip_lm", 11: "raise_b_lip_rm", 53: "stretch_l_cornerlip_o",
                                 54: "stretch_r_cornerlip_o", 59: "raise_l_cornerlib_o"})), None,
     options={"strict_bifs": False}, covers=["D17", "opt:strict_bifs"],
     hand=[(0, 0, 3, (3.0, 40 * MNS * 0.001, 0.0)), (0, 0, 2, (2.0 + 64 * 50 / 1024 * 0.001, 0.0, 0.0)),
           (0, 0, 6, (6.0, -30 * MNS * 0.001, 0.0)), (0, 0, 7, (7.0 - 20 * 50 / 1024 * 0.001, 0.0, 0.0)),
           (0, 0, 8, (8.0, 15 * MNS * 0.001, 15 * MNS * 0.001)), (0, 0, 1, (1.0, 0.0, 0.0))])
m = strip("Skin", 3)
case("d17_texture_coords_alias", "D17", "FDP.textureCoords (IM1 spelling) is accepted for textureCoord",
     one_face([line_table(4, m, 0, (0, -0.01, 0))], shapes(m),
              fdp_extra="textureCoords TextureCoordinate { point [ 0 0, 1 0, 1 1 ] }"),
     stream(25, [(0, {4: 1024})]), covers=["D17", "field:FDP.textureCoords"], hand=[(0, 0, 0, (0.0, -0.3, 0.0))])
case("d17_strict_bifs_gpac_names", "D17", "strict_bifs=True accepts the GPAC names",
     dataclasses.replace(fapnode_face(FapNode({6: 30, 10: 40})), bifs=True), None, options={"strict_bifs": True},
     covers=["D17", "opt:strict_bifs", "D18"])
case("d17_stream_overrides_node", "D17", "with a stream, the scene's FAP node is ignored (warning)",
     fapnode_face(FapNode({3: 512})), stream(25, [(0, {6: 100}), (1, {})]), covers=["D17"],
     hand=[(0, 0, 0, (0.0, 0.0, 0.0))])

# ------------------------------------------------------------------------------------------------ FAP groups
GROUPS = {2: range(3, 19), 3: range(19, 31), 4: range(31, 39), 5: range(39, 43), 6: range(43, 48),
          7: range(48, 51), 8: range(51, 61), 9: range(61, 65), 10: range(65, 69)}
for grp, faps in GROUPS.items():
    faps = list(faps)
    m = Mesh(f"Group{grp}", [(float(i), 0.0, 0.0) for i in range(len(faps) + 2)],
             [[i, i + 1, i + 2] for i in range(len(faps))])
    au = {f: 1000 if UNITS[f - 1] == "AU" else 1 for f in faps}     # angle FAPs: larger values (AU = 1e-5 rad)
    tables = [line_table(f, m, i, tuple(c * au[f] for c in (0.001 * ((i % 3) - 1), 0.002, 0.0005 * (i % 2))),
                         borders=(-400000, 0, 400000)) for i, f in enumerate(faps)]
    recs = [(0, {f: 10 * (i + 1) * (-1) ** i * au[f] for i, f in enumerate(faps)}),
            (1, {f: (100 + 3 * i) * au[f] for i, f in enumerate(faps) if i % 2 == 0}),
            (5, {f: -7 * (i + 1) * au[f] for i, f in enumerate(faps)})]
    case(f"group{grp:02d}_faps_{faps[0]}_{faps[-1]}", "FAP groups", f"FAP group {grp}: one table per FAP "
         f"{faps[0]}–{faps[-1]}, each in its own FAPU", one_face(tables, shapes(m)), stream(25, recs),
         covers=[f"group:{grp}", "D1", "D3", "D6"])

m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(21)], [[i, i + 1, i + 2] for i in range(19)])
g1 = [Table(1, v, meshes=[MeshEntry(m, [0, 63], [v], [(0, 0.001 * v, 0)])]) for v in range(1, 15)]
g1 += [Table(2, e, meshes=[MeshEntry(m, [0, 63], [14 + e], [(0, 0, 0.002 * e)])]) for e in range(1, 7)]
recs = [Record(i, {}, (1 + i % 14, 1 + (i * 5) % 14, (i * 9) % 64, i % 2), (1 + i % 6, (i * 7) % 64, 1 + (i * 4) % 6,
                                                                            (i * 11) % 64, 0, i % 2))
        for i in range(20)]
case("group01_visemes_expressions", "FAP groups", "FAP group 1: all 14 viseme and 6 expression tables",
     one_face(g1, shapes(m)), stream(25, recs), covers=["group:1", "D5", "fap1", "fap2"])

# ------------------------------------------------------------------------------------------------ long streams
m = strip("Skin", 5)
head = Xf("Head", [Shape(m)], center=(0, -10, 0))
recs = []
for i in range(3000):
    if i % 97 == 13:
        continue                                # frame gaps
    low = {3: int(round(600 + 500 * math.sin(i / 17.0))), 48: int(round(20000 * math.sin(i / 41.0)))}
    if i % 5 != 0:
        low[19] = int(round(800 * math.cos(i / 9.0)))        # masked in 4 records of 5
    recs.append((i, low))
case("long_stream_3000", "long streams", "3000-frame stream (30 fps) with gaps and changing masks: mesh + rotation",
     one_face([line_table(3, m, 1, (0, -0.01, 0.002)), line_table(19, m, 6, (0, -0.02, 0)),
               Table(48, xforms=[XfEntry(head, 1, rotation_def=(1, 0, 0, 1))])], [head]),
     stream(30, recs), covers=["long", "D6", "D3", "D4"], tol=2e-4)

# ------------------------------------------------------------------------------------------------ more D9 / D17
m = strip("Skin", 3)
CASES.append(Case("d09_gzip_scene", "D9", "a gzip-compressed VRML97 scene (scene.wrl.gz)",
                  one_face([line_table(4, m, 2, (0, -0.002, 0.001))], shapes(m)), stream(25, [(0, {4: 300})]),
                  covers=["D9", "scene:gzip"], gzip_scene=True, hand=[(0, 0, 2, (2.0, -0.6 * MNS, 0.3 * MNS))]))

m = Mesh("All", [(float(i), 0.0, 0.0) for i in range(66)], [[i, i + 1, i + 2] for i in range(64)])
all_low = {f: (f * 7) % 90 - 30 for f in range(3, 69)}
all_low.update({f: v * 1000 for f, v in all_low.items() if UNITS[f - 1] == "AU"})
all_low = {f: (abs(v) if f in (3, 14, 41, 42, 47) else v) for f, v in all_low.items()}   # unidirectional FAPs
CASES.append(Case("d17_fap_node_all_fields", "D17", "a FAP node setting all 66 low-level fields by their GPAC names",
                  one_face([line_table(f, m, f - 3, (0, 0.01 * (1000 if UNITS[f - 1] == "AU" else 1), 0.001))
                            for f in range(3, 69)], shapes(m), fap_node=FapNode(all_low)), None,
                  covers=["D17", "field:FAP.low_level", "field:FAP.all"]))
