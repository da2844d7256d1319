"""D18 cases: the BIFS-typed form of every decision's worked example (FaceDefMesh names the Shape whose geometry
is the IndexedFaceSet; BT with one OrderedGroup at the top), D18's own worked example, and its errors."""

from __future__ import annotations

import dataclasses

from . import cases_core, cases_more
from .build import Case, ErrCase, one_face, stream
from .emit import scene_text
from .model import Mesh, MeshEntry, Scene, Shape, Table, Xf

CASES: list[Case | ErrCase] = []

# ------------------------------------------------------------- every worked example, in form (b) of rule 2
for c in [*cases_core.CASES, *cases_more.CASES]:
    if "worked example" not in c.title or not isinstance(c.scene, Scene):
        continue
    CASES.append(dataclasses.replace(
        c, name="d18_bifs_" + c.name, clause="D18", title="BIFS-typed form (D18) of: " + c.title,
        scene=dataclasses.replace(c.scene, bifs=True), covers=["D18", "d18:shape_form", *c.covers]))

# ------------------------------------------------------------- D18's worked example (Shape DEF'd in the graph)
skin = Mesh("Skin", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0)], [[0, 1, 3, 2]])
CASES.append(Case(
    "d18_worked_use_shape", "D18", "D18 worked example: faceSceneGraphNode USE SkinShape moves Skin's coord "
    "exactly as USE Skin does", Scene([one_face([Table(3, meshes=[MeshEntry(skin, [0, 1000], [1, 3],
                                                                               [(0, -0.001, 0), (0, -0.002, 0)])])],
                                                [Xf(None, [Shape(skin)], translation=(0, 1, 0))],
                                                graph_first=True).faces[0]], bifs=True),
    stream(25, [(0, {3: 512}), (1, {3: -256})]), covers=["D18", "d18:shape_form", "use:def_in_graph"],
    hand=[(0, 0, 1, (1.0, 1.0 - 0.015, 0.0)), (0, 0, 3, (1.0, 2.0 - 0.03, 0.0)), (0, 1, 3, (1.0, 2.0 + 0.015, 0.0))]))

# ------------------------------------------------------------- BT: one OrderedGroup at the top (rule 3)
lip = Mesh("Lip", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
CASES.append(Case(
    "d18_bt_ordered_group", "D18", "BT in the BIFS-typed form: one OrderedGroup holding the Face, FaceDefMesh "
    "names the Shape", dataclasses.replace(one_face([Table(4, meshes=[MeshEntry(lip, [0, 100], [2],
                                                                                [(0, 0.01, 0)])])],
                                                    [Shape(lip, material=True)]), fmt="bt", bifs=True),
    stream(25, [(0, {4: 30}), (1, {4: -60})]), covers=["D18", "d18:bt_top", "fmt:bt"],
    hand=[(0, 0, 2, (0.0, 1.0 + 30 * 0.01 * 30 / 1024, 0.0)), (0, 1, 2, (0.0, 1.0 - 60 * 0.01 * 30 / 1024, 0.0))]))

# ------------------------------------------------------------- errors
OK_STREAM = stream(25, [(0, {3: 100})])
jaw = Mesh("Jaw", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [[0, 1, 2]])
ifs_form = one_face([Table(3, meshes=[MeshEntry(jaw, [0, 1000], [0], [(0, -0.001, 0)])])], [Shape(jaw)])
CASES.append(ErrCase(
    "d18_err_strict_bifs_ifs_target", "D18", "strict_bifs=True: an IndexedFaceSet as faceSceneGraphNode is not an "
    "SF3DNode (rule 1 warning made an error)", ifs_form, OK_STREAM, "ParseError", "scene.wrl",
    ("faceSceneGraphNode DEF Jaw", 0, 19), options={"strict_bifs": True}, covers=["D18", "opt:strict_bifs"],
    contains="IndexedFaceSet is not an SF3DNode (FaceDefMesh.faceSceneGraphNode; write the Shape)"))

# a first FaceDefMesh whose target is a Shape with a Box geometry (the Jaw entry follows unchanged)
box = scene_text(ifs_form).replace("faceSceneGraphNode DEF Jaw IndexedFaceSet {",
                                   "faceSceneGraphNode Shape { geometry Box { } }\n"
                                   "            intervalBorders [ 0 1 ] coordIndex [ ] displacements [ ] }\n"
                                   "            FaceDefMesh { faceSceneGraphNode DEF Jaw IndexedFaceSet {")
CASES.append(ErrCase(
    "d18_err_shape_without_ifs", "D18", "a Shape whose geometry is not an IndexedFaceSet as faceSceneGraphNode "
    "is an error at the field (rule 2)", box, OK_STREAM, "ValidationError", "scene.wrl",
    ("faceSceneGraphNode Shape", 0, 19), covers=["D18"], contains="Shape with a Box geometry"))
