"""Sample effects into FaceDefTables (D2–D5) and assemble the Face scene.

Low-level tables (fapID 3..68): for each FaceDefMesh the trajectory of every listed vertex is sampled at the
interval borders I_j; D[k][j] = (Δ_k(I_{j+1}) − Δ_k(I_j)) / ((I_{j+1} − I_j) · FAPU_f), so that the D3 integral
reproduces the sampled positions exactly at the borders (table_units="fapu", vertex-major, D2).
Transform-driven FAPs get FaceDefTransform entries (D4: rotation = fieldId 1, scale = 2, translation = 3).

Visemes and expressions (D5): the full shape is the sum of the low-level effects at the recipe's FAP
values; the table has borders [0 63] and D = Δ_full / 63, rotations and translations likewise per unit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import spec
from ..scene.nodes import Node, Scene
from . import kinds
from .builder import Effect, EffectBuilder
from .paths import rotation_matrix
from .rig import Rig

#: displacements below this (model units) at every border are dropped (sparse tables)
NEGLIGIBLE = 0.004
DECIMALS = 5

GROUP_DEF = {"head": "Head", "jaw": "Jaw", "eye_l": "LeftEye", "eye_r": "RightEye", "pupil_l": "LeftPupil",
             "pupil_r": "RightPupil"}


def _round(a: np.ndarray, decimals: int = DECIMALS) -> np.ndarray:
    out = np.round(np.asarray(a, np.float64), decimals)
    out[out == 0] = 0.0      # no negative zeros in the text
    return out


def sample_mesh(motion_traj, index: np.ndarray, borders: tuple[int, ...], unit: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """(coordIndex (K',), displacements (K'·(N−1), 3)) for one trajectory sampled at the borders."""
    pos = np.stack([motion_traj(b * unit) for b in borders])          # (N, K, 3)
    keep = np.abs(pos).max(axis=(0, 2)) >= NEGLIGIBLE
    pos = pos[:, keep]
    idx = np.asarray(index)[keep]
    steps = np.diff(np.asarray(borders, np.float64)) * unit             # (N-1,)
    D = np.diff(pos, axis=0) / steps[:, None, None]                     # (N-1, K, 3)
    D = np.transpose(D, (1, 0, 2)).reshape(-1, 3)                       # vertex-major (D2)
    order = np.argsort(idx, kind="stable")
    n_int = len(borders) - 1
    D = D.reshape(len(idx), n_int, 3)[order].reshape(-1, 3)
    return idx[order].astype(np.int64), _round(D)


class TableBuilder:
    """Holds the scene nodes of a rig and produces its FaceDefTables."""

    def __init__(self, rig: Rig, recipes: dict[int, dict[str, Any]]) -> None:
        self.rig = rig
        self.recipes = recipes
        self.eff = EffectBuilder(rig)
        self.fapu = self.eff.fapu
        self.unit = self.eff.unit
        self.effects: dict[int, Effect] = {}
        for f in range(3, 69):
            self.effects[f] = kinds.build(self.eff, recipes[f])
        self.ifs: dict[str, Node] = {}
        self.shapes: dict[str, Node] = {}
        self.transforms: dict[str, Node] = {}
        self._build_graph()

    # -- scene graph -----------------------------------------------------------------------------------------
    def _ifs(self, part) -> Node:
        coord = Node("Coordinate", {"point": _round(part.vertices, 4)})
        f = np.column_stack([part.faces, -np.ones(len(part.faces), np.int64)]).ravel()
        fields: dict[str, Any] = {"coord": coord}
        if part.colors is not None:
            fields["color"] = Node("Color", {"color": _round(np.clip(part.colors, 0, 1), 3)})
        fields["coordIndex"] = f.astype(np.int64)
        if part.texcoords is not None and part.tex_faces is not None:
            fields["texCoord"] = Node("TextureCoordinate", {"point": _round(part.texcoords, 5)})
            tf = np.column_stack([part.tex_faces, -np.ones(len(part.tex_faces), np.int64)]).ravel()
            fields["texCoordIndex"] = tf.astype(np.int64)
        fields["creaseAngle"] = 3.0 if part.role not in ("teeth_upper", "teeth_lower") else 1.0
        if part.role == "skin":
            fields["solid"] = False
        return Node("IndexedFaceSet", fields, def_name=part.name)

    def _shape(self, part) -> Node:
        mat = Node("Material", {"diffuseColor": np.asarray(part.diffuse, float),
                                "specularColor": np.array([0.12, 0.12, 0.12]), "shininess": 0.15})
        shape = Node("Shape", {"appearance": Node("Appearance", {"material": mat}), "geometry": self.ifs[part.name]},
                     def_name=part.name + "Shape")
        self.shapes[part.name] = shape  # what FaceDefMesh names: the BIFS-typed form (D18 rule 3)
        return shape

    def _build_graph(self) -> None:
        rig = self.rig
        for part in rig.parts:
            self.ifs[part.name] = self._ifs(part)
        kids: dict[str, list[Node]] = {g: [] for g in GROUP_DEF}
        for part in rig.parts:
            kids[part.group].append(self._shape(part))

        def tr(group: str, centre: np.ndarray, children: list[Node]) -> Node:
            node = Node("Transform", {"center": _round(centre, 4), "children": children},
                        def_name=GROUP_DEF[group])
            self.transforms[group] = node
            return node

        for side, eye, pupil in ((1, "eye_l", "pupil_l"), (-1, "eye_r", "pupil_r")):
            if kids[pupil]:
                kids[eye].append(tr(pupil, rig.pupil_centres[side], kids[pupil]))
            if kids[eye]:
                kids["head"].append(tr(eye, rig.eye_centres[side], kids[eye]))
        if kids["jaw"]:
            pivot, _, _ = self.eff.jaw_rates()
            kids["head"].append(tr("jaw", pivot, kids["jaw"]))
        tr("head", rig.fp("7.1"), kids["head"])

    # -- tables ----------------------------------------------------------------------------------------------
    def _transform_entries(self, items: list[tuple[str, int, np.ndarray]]) -> list[Node]:
        out = []
        for group, fid, val in items:
            node = self.transforms.get(group)
            if node is None:
                continue
            f: dict[str, Any] = {"faceSceneGraphNode": node, "fieldId": int(fid)}
            if fid == 1:
                f["rotationDef"] = _round(val, 9)
            elif fid == 2:
                f["scaleDef"] = _round(val, 7)
            else:
                f["translationDef"] = _round(val, 7)
            out.append(Node("FaceDefTransform", f))
        return out

    def low_level_table(self, f: int) -> Node:
        e = self.effects[f]
        unit = float(self.unit[f])
        meshes = []
        for m in e.meshes:
            idx, D = sample_mesh(m.traj, m.index, e.borders, unit)
            if len(idx) == 0:
                continue
            meshes.append(Node("FaceDefMesh", {"faceSceneGraphNode": self.shapes[m.part],
                                               "intervalBorders": np.asarray(e.borders, np.int64),
                                               "coordIndex": idx, "displacements": D}))
        return Node("FaceDefTables", {"fapID": f, "faceDefMesh": meshes,
                                      "faceDefTransform": self._transform_entries(e.transforms)})

    def full_shape(self, values: dict[int, float]) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]],
                                                             list[tuple[str, int, np.ndarray]]]:
        """Summed displacement per part (indices, (K, 3)) and composed Transform changes at the values."""
        acc: dict[str, dict[int, np.ndarray]] = {}
        rot: dict[str, np.ndarray] = {}
        trans: dict[str, np.ndarray] = {}
        for f in sorted(values):
            P = values[f]
            e = self.effects[f]
            a = P * float(self.unit[f])
            for m in e.meshes:
                d = m.traj(a)
                tgt = acc.setdefault(m.part, {})
                for i, vec in zip(m.index.tolist(), d):
                    if i in tgt:
                        tgt[i] = tgt[i] + vec
                    else:
                        tgt[i] = vec.copy()
            for group, fid, val in e.transforms:
                if fid == 1:
                    R = rotation_matrix(val[:3], val[3] * a)
                    rot[group] = rot.get(group, np.eye(3)) @ R
                elif fid == 3:
                    trans[group] = trans.get(group, np.zeros(3)) + val * a
        meshes = {}
        for part, tgt in acc.items():
            idx = np.array(sorted(tgt), np.int64)
            meshes[part] = (idx, np.array([tgt[i] for i in idx.tolist()]).reshape(-1, 3))
        tr = []
        for group, R in rot.items():
            ang = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
            if ang < 1e-12:
                continue
            ax = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
            ax /= np.linalg.norm(ax)
            tr.append((group, 1, np.array([*ax, ang])))
        for group, t in trans.items():
            tr.append((group, 3, t))
        return meshes, tr

    def high_level_table(self, fap_id: int, select: int, values: dict[int, float]) -> Node:
        meshes_full, trs = self.full_shape(values)
        meshes = []
        for part in [p.name for p in self.rig.parts]:
            if part not in meshes_full:
                continue
            idx, d = meshes_full[part]
            keep = np.abs(d).max(axis=1) >= NEGLIGIBLE
            if not keep.any():
                continue
            meshes.append(Node("FaceDefMesh", {"faceSceneGraphNode": self.shapes[part],
                                               "intervalBorders": np.array([0, 63], np.int64),
                                               "coordIndex": idx[keep], "displacements": _round(d[keep] / 63.0)}))
        tr_entries = []
        for group, fid, val in trs:
            if fid == 1:
                tr_entries.append((group, 1, np.array([*val[:3], val[3] / 63.0])))
            else:
                tr_entries.append((group, fid, val / 63.0))
        return Node("FaceDefTables", {"fapID": fap_id, "highLevelSelect": select, "faceDefMesh": meshes,
                                      "faceDefTransform": self._transform_entries(tr_entries)})

    def scene(self, visemes: dict[int, dict[int, float]], expressions: dict[int, dict[int, float]],
              name: str = "Face", source: str = "<mpeg4fa.authoring>") -> Scene:
        tables = []
        for v in range(1, 15):
            tables.append(self.high_level_table(1, v, visemes[v]))
        for x in range(1, 7):
            tables.append(self.high_level_table(2, x, expressions[x]))
        for f in range(3, 69):
            tables.append(self.low_level_table(f))
        fdp = Node("FDP", {"featurePointsCoord": Node("Coordinate", {"point": _round(self.rig.points, 4)}),
                           "faceDefTables": tables, "faceSceneGraph": [self.transforms["head"]]})
        face = Node("Face", {"fdp": fdp}, def_name=name)
        info = Node("WorldInfo", {"title": "mpeg4fa face model",
                                  "info": ["FAPU (D1, model units): " + ", ".join(
                                      f"{k}={self.fapu[k]:.4g}" for k in spec.FAPU_NAMES),
                                      "generated by mpeg4fa.authoring; +x = the face's left, +y up, +z forward"]})
        return Scene(roots=[info, face], source=source, defs={name: face})
