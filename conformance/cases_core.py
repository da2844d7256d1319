"""Positive cases for D1–D5, D13 (FAPU, FaceDefMesh layout and trajectory, FaceDefTransform, FAP 1/2)."""

from __future__ import annotations

import math

from .build import ENS, ES, IRISD, MNS, MW, Case, fp, one_face, shapes, strip, stream, tri
from .model import Mesh, MeshEntry, Shape, Table, Xf, XfEntry

CASES: list[Case] = []


def case(*a, **k) -> Case:
    c = Case(*a, **k)
    CASES.append(c)
    return c


def line_table(fap: int, mesh: Mesh, vertex: int, d, borders=(-1000, 0, 1000), select=None) -> Table:
    """A table that moves one vertex with the same vector d on every interval (a linear trajectory)."""
    n_int = len(borders) - 1
    return Table(fap, select, meshes=[MeshEntry(mesh, list(borders), [vertex], [tuple(d)] * n_int)])


# ------------------------------------------------------------------------------------------------ D1
m = strip("Skin", 6)
case("d01_fapu_from_fdp", "D1", "FAPU from featurePointsCoord; one FAP per FAPU (MNS, IRISD, ES, ENS, MW)",
     one_face([line_table(3, m, 0, (0, -1, 0)), line_table(19, m, 1, (0, -1, 0)),
               line_table(27, m, 2, (0, 0, 1)), line_table(31, m, 3, (0, 1, 0)),
               line_table(6, m, 4, (1, 0, 0))], shapes(m)),
     stream(25, [(0, {3: 512, 19: 1024, 27: 1024, 31: 1024, 6: 1024})]),
     covers=["D1", "D3", "D12"],
     # D1 worked example: open_jaw 512 -> 15 model units; close_t_l_eyelid 1024 -> 16 = IRISD0.
     hand=[(0, 0, 0, (0.0, -15.0, 0.0)), (0, 0, 1, (1.0, -16.0, 0.0)), (0, 0, 2, (2.0, 0.0, 69.0)),
           (0, 0, 3, (3.0, 51.0, 0.0)), (0, 0, 4, (54.0, 0.0, 0.0))])

m = strip("Skin", 3)
mirrored = fp(p3_5=(-34.5, 100.0, 18.0), p3_6=(34.5, 100.0, 18.0))
case("d01_fapu_option", "D1", "explicit fapu option overrides (and excuses) a bad FDP",
     one_face([line_table(3, m, 0, (0, -1, 0)), line_table(37, m, 1, (1, 0, 0))], shapes(m), mirrored),
     stream(25, [(0, {3: 512, 37: 256}), (1, {3: -100, 37: 10})]),
     options={"fapu": {"ES0": 100, "IRISD0": 20, "ENS0": 40, "MNS0": 64, "MW0": 80}},
     covers=["D1", "opt:fapu"],
     hand=[(0, 0, 0, (0.0, -32.0, 0.0)), (0, 0, 1, (1.0 + 25.0, 0.0, 0.0))])

m = strip("Skin", 3)
case("d01_no_fapu_needed_model_units", "D1", "table_units=model needs no FAPU: a mirrored FDP is no error",
     one_face([line_table(3, m, 0, (0, -0.01, 0))], shapes(m), mirrored),
     stream(25, [(0, {3: 100})]), options={"table_units": "model"}, covers=["D1", "D3", "opt:table_units"],
     hand=[(0, 0, 0, (0.0, -1.0, 0.0))])

head = Xf("Head", center=(0, -10, 0))
nose = Mesh("Nose", [(0.0, 0.0, 10.0), (1.0, 0.0, 10.0), (0.0, 1.0, 10.0)], [[0, 1, 2]])
head.children = [Shape(nose)]
case("d01_au_only_no_fdp", "D1", "only angle FAPs: no featurePointsCoord is needed",
     one_face([Table(49, xforms=[XfEntry(head, 1, rotation_def=(0, 1, 0, 1))])], [head], points=None),
     stream(25, [(0, {49: 10000})]), covers=["D1", "D4", "D12"],
     hand=[(0, 0, 0, (0.998334, 0.0, 9.950042))])

# ------------------------------------------------------------------------------------------------ D2
m = strip("Lip", 3)
ent = MeshEntry(m, [-100, 0, 50, 200], [1, 4],
                [(0, 0.01, 0), (0, -0.02, 0), (0, -0.01, 0.005), (0.01, 0, 0), (0.02, 0, 0), (0.03, 0, 0.01)])
case("d02_vertex_major", "D2", "displacements vertex-major: k·(N−1)+j (two vertices, three intervals)",
     one_face([Table(4, meshes=[ent])], shapes(m)),
     stream(25, [(0, {4: 120}), (1, {4: -40}), (2, {4: 300}), (3, {4: 25})]),
     covers=["D2", "D3", "field:FaceDefMesh.coordIndex", "field:FaceDefMesh.displacements"])

m = strip("Lip", 3)
vm = [(0, 0.01, 0), (0, -0.02, 0), (0, -0.01, 0.005), (0.01, 0, 0), (0.02, 0, 0), (0.03, 0, 0.01)]
im = [vm[0], vm[3], vm[1], vm[4], vm[2], vm[5]]        # the same vectors written interval-major
case("d02_interval_major", "D2", "displacement_order=interval reads displacements[j·K+k]",
     one_face([Table(4, meshes=[MeshEntry(m, [-100, 0, 50, 200], [1, 4], im)])], shapes(m)),
     stream(25, [(0, {4: 120}), (1, {4: -40}), (2, {4: 300}), (3, {4: 25})]),
     options={"displacement_order": "interval"}, covers=["D2", "opt:displacement_order"])

m = strip("Lip", 3)
case("d02_empty_entry", "D2", "a FaceDefMesh with K = 0 and no displacements is valid and has no effect",
     one_face([Table(4, meshes=[MeshEntry(m, [0, 100], [], [])]), line_table(5, m, 0, (0, 0.5, 0))],
              shapes(m)),
     stream(25, [(0, {4: 100, 5: 64})]), covers=["D2"])

# ------------------------------------------------------------------------------------------------ D3
ABC = [(0, 0.01, 0), (0, -0.02, 0), (0, -0.01, 0.005)]
WORKED_P = [120, -40, 300, -150, 25, 0]
m = Mesh("Lip", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
case("d03_worked_extrapolate", "D3", "D3 worked example, beyond=extrapolate (FAP 4, MNS)",
     one_face([Table(4, meshes=[MeshEntry(m, [-100, 0, 50, 200], [0], ABC)])], shapes(m)),
     stream(25, [(i, {4: p}) for i, p in enumerate(WORKED_P)]), covers=["D3", "opt:beyond", "D1"],
     hand=[(0, 0, 0, (0, -0.0498046875, 0.01025390625)), (0, 1, 0, (0, -0.01171875, 0)),
           (0, 2, 0, (0, -0.1025390625, 0.03662109375)), (0, 3, 0, (0, -0.0439453125, 0)),
           (0, 4, 0, (0, -0.0146484375, 0)), (0, 5, 0, (0, 0, 0))])

m = Mesh("Lip", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
case("d03_worked_clamp", "D3", "D3 worked example, beyond=clamp",
     one_face([Table(4, meshes=[MeshEntry(m, [-100, 0, 50, 200], [0], ABC)])], shapes(m)),
     stream(25, [(i, {4: p}) for i, p in enumerate(WORKED_P)]), options={"beyond": "clamp"},
     covers=["D3", "opt:beyond"],
     hand=[(0, 0, 0, (0, -0.0498046875, 0.01025390625)), (0, 1, 0, (0, -0.01171875, 0)),
           (0, 2, 0, (0, -0.0732421875, 0.02197265625)), (0, 3, 0, (0, -0.029296875, 0)),
           (0, 4, 0, (0, -0.0146484375, 0)), (0, 5, 0, (0, 0, 0))])

m = Mesh("Lip", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
case("d03_table_units_model", "D3", "table_units=model: displacements are model units per FAP unit",
     one_face([Table(4, meshes=[MeshEntry(m, [-100, 0, 50, 200], [0], ABC)])], shapes(m)),
     stream(25, [(0, {4: 120}), (1, {4: -40})]), options={"table_units": "model"},
     covers=["D3", "opt:table_units"], hand=[(0, 0, 0, (0, -1.7, 0.35)), (0, 1, 0, (0, -0.4, 0))])

for beyond, want in (("extrapolate", -20 * MNS), ("clamp", 0.0)):
    m = tri("Lip")
    case(f"d03_one_sided_{beyond}", "D3", f"one-sided borders [0 100], P = −20, beyond={beyond}",
         one_face([Table(4, meshes=[MeshEntry(m, [0, 100], [0], [(0, 1, 0)])])], shapes(m)),
         stream(25, [(0, {4: -20}), (1, {4: 150})]), options={"beyond": beyond}, covers=["D3", "opt:beyond"],
         hand=[(0, 0, 0, (0.0, want, 0.0))])

m = tri("Lip")
case("d03_upper_border_zero", "D3", "borders [-80 -30 0]: positive P continues the last interval's slope",
     one_face([Table(5, meshes=[MeshEntry(m, [-80, -30, 0], [0], [(0, 0, 1), (0, 1, 0)])])], shapes(m)),
     stream(25, [(0, {5: 40}), (1, {5: -50}), (2, {5: -100})]), covers=["D3"],
     hand=[(0, 0, 0, (0.0, 40 * MNS, 0.0)), (0, 1, 0, (0.0, -30 * MNS, -20 * MNS)),
           (0, 2, 0, (0.0, -30 * MNS, -70 * MNS))])

m = strip("Lip", 3)
case("d03_sum_of_faps", "D3", "displacements of several FAPs on one vertex add",
     one_face([Table(4, meshes=[MeshEntry(m, [-100, 0, 50, 200], [2], ABC)]),
               line_table(5, m, 2, (0, 1024 * 0.01 / 30, 0)), line_table(16, m, 2, (0, 0, 0.001))], shapes(m)),
     stream(25, [(0, {4: 120, 5: 30}), (1, {4: 120}), (2, {5: 30, 16: -700})]), covers=["D3"],
     hand=[(0, 1, 2, (2.0, -0.0498046875 + 0.3, 0.01025390625))])

m = strip("Lip", 2)
case("d03_border_continuity", "D3", "trajectory is continuous at and between borders (many P)",
     one_face([Table(17, meshes=[MeshEntry(m, [-300, -120, -7, 0, 9, 64, 500],
                                           [0, 3], [(0.001 * (j + 1), -0.002 * j, 0.0005) for j in range(6)]
                                           + [(-0.003, 0.001 * j, 0.002) for j in range(6)])])], shapes(m)),
     stream(30, [(i, {17: p}) for i, p in enumerate([-400, -300, -121, -120, -119, -8, -7, -6, -1, 0, 1, 8, 9,
                                                     10, 63, 64, 65, 499, 500, 501, 777])]), covers=["D3", "D2"])

# ------------------------------------------------------------------------------------------------ D4


def head_rig() -> tuple[Xf, Mesh]:
    """D4 worked-example Transform: center (0, −10, 0), a point at (0, 0, 10) in its children."""
    n = Mesh("Nose", [(0.0, 0.0, 10.0), (1.0, 0.0, 10.0), (0.0, 1.0, 10.0)], [[0, 1, 2]])
    h = Xf("Head", [Shape(n)], center=(0, -10, 0))
    return h, n


h, n = head_rig()
case("d04_rotation_yaw", "D4", "worked example 1: FAP 49 head_yaw 10000 AU about +y",
     one_face([Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 1))])], [h]),
     stream(25, [(0, {49: 10000}), (1, {49: -10000}), (2, {49: 0})]),
     covers=["D4", "field:FaceDefTransform.rotationDef", "field:FaceDefTransform.fieldId", "xf:center"],
     hand=[(0, 0, 0, (0.998334, 0.0, 9.950042)), (0, 1, 0, (-0.998334, 0.0, 9.950042)),
           (0, 2, 0, (0.0, 0.0, 10.0))])

h, n = head_rig()
case("d04_rotation_order", "D4", "worked example 2: R_neutral·R_48·R_49 (fapID order, not document order)",
     one_face([Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 1))]),
               Table(48, xforms=[XfEntry(h, 1, rotation_def=(1, 0, 0, 1))])], [h]),
     stream(25, [(0, {48: 10000, 49: 10000})]), covers=["D4"],
     hand=[(0, 0, 0, (0.998334, -1.043305, 10.898667))])

h, n = head_rig()
h.rotation = (0, 0, 1, 0.3)
case("d04_rotation_neutral", "D4", "neutral rotation composed on the left: R_neutral·R(axis, a·angle)",
     one_face([Table(50, xforms=[XfEntry(h, 1, rotation_def=(0, 0, 2, 1))])], [h]),
     stream(25, [(0, {50: 0}), (1, {50: 20000})]), covers=["D4"])

h = Xf("Jaw", [Shape(tri("Chin", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]))], translation=(0, -4, 1))
case("d04_translation", "D4", "worked example 3: FAP 3 open_jaw 512 drives translation (0, −5.5, 1.3)",
     one_face([Table(3, xforms=[XfEntry(h, 3, translation_def=(0, -0.1, 0.02))])], [h]),
     stream(25, [(0, {3: 512})]), covers=["D4", "field:FaceDefTransform.translationDef"],
     hand=[(0, 0, 0, (0.0, -5.5, 1.3)), (0, 0, 1, (1.0, -5.5, 1.3))])

h = Xf("Pupil", [Shape(tri("PupilDisc", [(1.0, 1.0, 1.0), (2.0, 0.0, 0.0), (0.0, 2.0, 0.0)]))])
case("d04_scale", "D4", "worked example 4: FAP 29 dilate_l_pupil ±128 scales by (1.2, 1.2, 1) / (0.8, 0.8, 1)",
     one_face([Table(29, xforms=[XfEntry(h, 2, scale_def=(1.1, 1.1, 1))])], [h]),
     stream(25, [(0, {29: 128}), (1, {29: -128})]), covers=["D4", "field:FaceDefTransform.scaleDef"],
     hand=[(0, 0, 0, (1.2, 1.2, 1.0)), (0, 1, 0, (0.8, 0.8, 1.0))])

h = Xf("Pupil", [Shape(tri("PupilDisc", [(1.0, 1.0, 1.0), (2.0, 0.0, 0.0), (0.0, 2.0, 0.0)]))], scale=(2, 1, 1))
case("d04_scale_nonpositive", "D4", "a scale component ≤ 0 is used as computed (warning only)",
     one_face([Table(29, xforms=[XfEntry(h, 2, scale_def=(1.1, 1.1, 1))]),
               Table(30, xforms=[XfEntry(h, 2, scale_def=(1, 1.5, 1))])], [h]),
     stream(25, [(0, {29: -1024, 30: 64})]), covers=["D4"],
     hand=[(0, 0, 0, (2 * (1 - 1.6), (1 - 1.6) * 1.5, 1.0))])

h, n = head_rig()
case("d04_transform_units_model", "D4", "worked example 5: transform_units=model, rotationDef angle per AU",
     one_face([Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 0.00001))])], [h]),
     stream(25, [(0, {49: 10000})]), options={"transform_units": "model"}, covers=["D4", "opt:transform_units"],
     hand=[(0, 0, 0, (0.998334, 0.0, 9.950042))])

h, n = head_rig()
case("d04_table_units_not_transforms", "D4", "table_units=model leaves FaceDefTransform amplitudes unchanged",
     one_face([Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 1))])], [h]),
     stream(25, [(0, {49: 10000})]), options={"table_units": "model"}, covers=["D4", "opt:table_units"],
     hand=[(0, 0, 0, (0.998334, 0.0, 9.950042))])

h, n = head_rig()
case("d04_fieldid_default", "D4", "fieldId not written = 1 (rotation)",
     one_face([Table(49, xforms=[XfEntry(h, None, rotation_def=(0, 1, 0, 1))])], [h]),
     stream(25, [(0, {49: 10000})]), covers=["D4"], hand=[(0, 0, 0, (0.998334, 0.0, 9.950042))])

h = Xf("Jaw", [Shape(strip("Chin", 3, y=-5))], center=(0, 0, -2))
case("d04_length_fap_rotation", "D4", "open_jaw drives a rotation: angle in radians per model unit (a = P·MNS)",
     one_face([Table(3, xforms=[XfEntry(h, 1, rotation_def=(1, 0, 0, 0.02))])], [h]),
     stream(25, [(0, {3: 512}), (1, {3: 1024})]), covers=["D4", "D1"])

h, n = head_rig()
case("d04_entries_document_order", "D4", "several FaceDefTransform entries of one table compose in document order",
     one_face([Table(49, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 1)), XfEntry(h, 1, rotation_def=(1, 0, 0, 1)),
                                 XfEntry(h, 3, translation_def=(10, 0, 0)), XfEntry(h, 2, scale_def=(1, 2, 1))])],
              [h]),
     stream(25, [(0, {49: 10000}), (1, {49: -5000})]), covers=["D4", "D13"])

h = Xf("Brow", [Shape(strip("BrowMesh", 3, y=60))])
m = strip("Cheek", 3)
case("d04_mesh_and_transform", "D4", "one table with both a FaceDefMesh and a FaceDefTransform",
     one_face([Table(31, meshes=[MeshEntry(m, [-900, 0, 900], [1], [(0, 0.5, 0), (0, 1, 0)])],
                     xforms=[XfEntry(h, 3, translation_def=(0, 1, 0))])], [h, Shape(m)]),
     stream(25, [(0, {31: 300}), (1, {31: -200})]), covers=["D4", "D3", "field:FaceDefTables.faceDefMesh",
                                                           "field:FaceDefTables.faceDefTransform"])

# ------------------------------------------------------------------------------------------------ D13
m = strip("Chin", 3)
h = Xf("Jaw", [Shape(tri("JawBone"))])
case("d13_two_tables_one_fap", "D13", "two FaceDefTables for FAP 3: mesh displacements add, transforms compose",
     one_face([line_table(3, m, 0, (0, -0.01, 0)), Table(3, xforms=[XfEntry(h, 3, translation_def=(0, -0.001, 0))]),
               line_table(3, m, 0, (0, 0, 0.02)), Table(3, xforms=[XfEntry(h, 1, rotation_def=(1, 0, 0, 0.001))])],
              [Shape(m), h]),
     stream(25, [(0, {3: 1024}), (1, {3: 300})]), covers=["D13", "D3", "D4"],
     hand=[(0, 0, 0, (0.0, -0.3, 0.6))])

# ------------------------------------------------------------------------------------------------ D5
m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(8)], [[0, 1, 2, 3], [4, 5, 6, 7]])
vis_tables = [Table(1, 1, meshes=[MeshEntry(m, [0, 63], [7], [(0, 0.01, 0)])]),
              Table(1, 10, meshes=[MeshEntry(m, [0, 63], [7], [(0, -0.02, 0)])])]
case("d05_viseme_blend", "D5", "worked example: PP at 40 and aa at 63 − 40 = 23 move vertex 7 by (0, −0.06, 0)",
     one_face(vis_tables, shapes(m)),
     stream(25, [(0, {}, (1, 10, 40, 0)), (1, {}, (10, 1, 40, 0)), (2, {}, (1, 10, 63, 1)), (3, {}, (1, 10, 0, 0))]),
     covers=["D5", "field:FaceDefTables.highLevelSelect", "fap1"],
     hand=[(0, 0, 7, (7.0, -0.06, 0.0)), (0, 1, 7, (7.0, -0.8 + 0.23, 0.0)), (0, 2, 7, (7.0, 0.63, 0.0)),
           (0, 3, 7, (7.0, -1.26, 0.0))])

m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(8)], [[0, 1, 2, 3], [4, 5, 6, 7]])
case("d05_highlevel_unit", "D5", "highlevel_amplitude=unit: P = b/63 (PP at 40/63)",
     one_face([Table(1, 1, meshes=[MeshEntry(m, [0, 1], [7], [(0, 0.63, 0)])]),
               Table(1, 10, meshes=[MeshEntry(m, [0, 1], [7], [(0, -1.26, 0)])])], shapes(m)),
     stream(25, [(0, {}, (1, 10, 40, 0))]), options={"highlevel_amplitude": "unit"},
     covers=["D5", "opt:highlevel_amplitude"], hand=[(0, 0, 7, (7.0, -0.06, 0.0))])

m = Mesh("Face", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
case("d05_expression_blend", "D5", "worked example: joy 63 + surprise 20 → (0.126, 0.143, 0); FAP 5 adds",
     one_face([Table(2, 1, meshes=[MeshEntry(m, [0, 63], [3], [(0.002, 0.001, 0)])]),
               Table(2, 6, meshes=[MeshEntry(m, [0, 63], [3], [(0, 0.004, 0)])]),
               line_table(5, m, 3, (0, 1 / 300, 0))], shapes(m)),
     stream(25, [(0, {}, None, (1, 63, 6, 20, 0, 0)), (1, {5: 102.4}, None, (1, 63, 6, 20, 0, 0))]),
     covers=["D5", "fap2"],
     hand=[(0, 0, 3, (3.126, 0.143, 0.0)), (0, 1, 3, (3.126, 0.153, 0.0))])

m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
case("d05_same_viseme_twice", "D5", "v1 = v2: the table applies twice, with b and 63 − b",
     one_face([Table(1, 4, meshes=[MeshEntry(m, [0, 30, 63], [2], [(0, 0.01, 0), (0.01, 0, 0)])])], shapes(m)),
     stream(25, [(0, {}, (4, 4, 10, 0)), (1, {}, (4, 4, 50, 0))]), covers=["D5"],
     hand=[(0, 0, 2, (2.0 + 0.23, 0.30 + 0.10, 0.0))])

m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
case("d05_unselectable_tables", "D5", "select 0 applies nothing; tables (1,0), (1,15), (2,0), (2,7) are never used",
     one_face([Table(1, 0, meshes=[MeshEntry(m, [0, 63], [0], [(0, 1, 0)])]),
               Table(1, 15, meshes=[MeshEntry(m, [0, 63], [1], [(0, 1, 0)])]),
               Table(2, 0, meshes=[MeshEntry(m, [0, 63], [2], [(0, 1, 0)])]),
               Table(2, 7, meshes=[MeshEntry(m, [0, 63], [3], [(0, 1, 0)])]),
               Table(1, 2, meshes=[MeshEntry(m, [0, 63], [3], [(0, 0, 0.01)])])], shapes(m)),
     stream(25, [(0, {}, (0, 2, 20, 0), (0, 63, 0, 50, 0, 0)), (1, {}, (2, 0, 20, 0), (0, 0, 0, 0, 0, 0))]),
     covers=["D5"], hand=[(0, 0, 3, (3.0, 0.0, 0.43)), (0, 1, 3, (3.0, 0.0, 0.2))])

m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(4)], [[0, 1, 2, 3]])
case("d05_default_select", "D5", "FaceDefTables without fapID and highLevelSelect fields: fapID 1, viseme 1",
     one_face([Table(1, None, meshes=[MeshEntry(m, [0, 63], [1], [(0, 0.01, 0)])])], shapes(m)),
     stream(25, [(0, {}, (1, 0, 63, 0)), (1, {}, (0, 1, 63, 0))]), covers=["D5"],
     hand=[(0, 0, 1, (1.0, 0.63, 0.0)), (0, 1, 1, (1.0, 0.0, 0.0))])

m = Mesh("Lip", [(float(i), 0.0, 0.0) for i in range(3)], [[0, 1, 2]])
case("d05_lowlevel_select_ignored", "D5", "highLevelSelect of a low-level table is ignored (0 and 37)",
     one_face([line_table(4, m, 0, (0, 0.001, 0), select=0), line_table(4, m, 1, (0, 0.001, 0), select=37)],
              shapes(m)),
     stream(25, [(0, {4: 1024})]), covers=["D5"], hand=[(0, 0, 0, (0.0, 0.03, 0.0)), (0, 0, 1, (1.0, 0.03, 0.0))])

h = Xf("Jaw", [Shape(tri("Chin"))])
case("d05_highlevel_transforms", "D5", "viseme/expression tables drive Transforms with a = P (FAPU 1); "
     "composition order 1, 2, then 3..68",
     one_face([Table(50, xforms=[XfEntry(h, 1, rotation_def=(0, 0, 1, 0.00001))]),
               Table(2, 3, xforms=[XfEntry(h, 1, rotation_def=(0, 1, 0, 0.01))]),
               Table(1, 5, xforms=[XfEntry(h, 3, translation_def=(0, -0.01, 0)),
                                   XfEntry(h, 1, rotation_def=(1, 0, 0, 0.005))])], [h]),
     stream(25, [(0, {50: 30000}, (5, 0, 63, 0), (3, 40, 0, 0, 0, 0)), (1, {50: 30000}, (0, 5, 13, 0))]),
     options={"transform_units": "model", "table_units": "model"}, covers=["D5", "D4"])

# Per-FAPU sanity numbers, used by the tests of the reference.
UNIT_VALUES = {"MNS": MNS, "ES": ES, "ENS": ENS, "IRISD": IRISD, "MW": MW, "AU": 1e-5}
assert math.isclose(MNS * 512, 15.0)
