"""The node-spec table: node type → fields (name, VRML field type, default, access), as data.

One table drives the parser (which fields a node has and how to read their values), the writer, default
filling (:meth:`Node.get <mpeg4fa.scene.nodes.Node.get>`) and range checks.  It covers the 54 VRML97 nodes
(ISO/IEC 14772-1), the MPEG-4 face nodes of MPEG4-FBA.md §5.2 (Face, FDP, FAP, FIT, FaceDefTables,
FaceDefMesh, FaceDefTransform, Viseme, Expression) and OrderedGroup, the BIFS grouping node GPAC's BT
writer uses as the top node.

``FieldSpec.type`` is a VRML field type name (``"MFVec3f"``, ``"SFNode"``...).  For node-valued fields of the
MPEG-4 nodes ``FieldSpec.ndt`` names the BIFS node data type (``"SFFDPNode"``); the parser checks the face NDTs.
``FieldSpec.bounds`` (inclusive ``(lo, hi)``) is checked item by item for SFInt32/MFInt32 fields where a
decision makes a violation a positioned error: fapID 1..68 (D10), the FIT fields (D8), the Viseme and
Expression selects, blends and intensities (D10, D17).

The FAP node's 66 low-level fields (FAPs 3..68, GPAC ``bifs_name``, D17) are SFInt32 with the BIFS default
``+I`` meaning "not transmitted"; it is represented by ``None``: ``FAP_NOT_SET``.  Use ``node.is_set(name)``
to tell transmitted fields.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .nodes import SFImage

#: default of the FAP node's low-level fields (BIFS ``+I``, "not set"; D17)
FAP_NOT_SET = None

#: number of float (or int) components per item of each numeric field type
ARITY: dict[str, int] = {
    "SFInt32": 1, "MFInt32": 1, "SFFloat": 1, "MFFloat": 1, "SFTime": 1, "MFTime": 1,
    "SFVec2f": 2, "MFVec2f": 2, "SFVec3f": 3, "MFVec3f": 3, "SFColor": 3, "MFColor": 3,
    "SFRotation": 4, "MFRotation": 4,
}
FIELD_TYPES: frozenset[str] = frozenset(ARITY) | {
    "SFBool", "SFString", "MFString", "SFImage", "SFNode", "MFNode"}
ACCESS: frozenset[str] = frozenset({"field", "exposedField", "eventIn", "eventOut"})


@dataclass(frozen=True)
class FieldSpec:
    """One field of a node interface.  ``default`` is shared: use :func:`default_value` for a fresh copy."""

    name: str
    type: str
    default: Any
    access: str
    ndt: str | None = None
    bounds: tuple[int, int] | None = None

    @property
    def is_mf(self) -> bool:
        return self.type.startswith("MF")

    @property
    def has_value(self) -> bool:
        """Whether the field can be given a value in a node body (fields and exposedFields)."""
        return self.access in ("field", "exposedField")


# --- the table, as text: "access type name default" per line (default as VRML text) ----------------------
_GROUP = """
  eventIn MFNode addChildren
  eventIn MFNode removeChildren
  exposedField MFNode children []
  field SFVec3f bboxCenter 0 0 0
  field SFVec3f bboxSize -1 -1 -1
"""
_INTERP = """
  eventIn SFFloat set_fraction
  exposedField MFFloat key []
"""

_VRML97 = f"""
Anchor {_GROUP}
  exposedField SFString description ""
  exposedField MFString parameter []
  exposedField MFString url []
Appearance
  exposedField SFNode material NULL
  exposedField SFNode texture NULL
  exposedField SFNode textureTransform NULL
AudioClip
  exposedField SFString description ""
  exposedField SFBool loop FALSE
  exposedField SFFloat pitch 1
  exposedField SFTime startTime 0
  exposedField SFTime stopTime 0
  exposedField MFString url []
  eventOut SFTime duration_changed
  eventOut SFBool isActive
Background
  eventIn SFBool set_bind
  exposedField MFFloat groundAngle []
  exposedField MFColor groundColor []
  exposedField MFString backUrl []
  exposedField MFString bottomUrl []
  exposedField MFString frontUrl []
  exposedField MFString leftUrl []
  exposedField MFString rightUrl []
  exposedField MFString topUrl []
  exposedField MFFloat skyAngle []
  exposedField MFColor skyColor [0 0 0]
  eventOut SFBool isBound
Billboard {_GROUP}
  exposedField SFVec3f axisOfRotation 0 1 0
Box
  field SFVec3f size 2 2 2
Collision {_GROUP}
  exposedField SFBool collide TRUE
  field SFNode proxy NULL
  eventOut SFTime collideTime
Color
  exposedField MFColor color []
ColorInterpolator {_INTERP}
  exposedField MFColor keyValue []
  eventOut SFColor value_changed
Cone
  field SFFloat bottomRadius 1
  field SFFloat height 2
  field SFBool side TRUE
  field SFBool bottom TRUE
Coordinate
  exposedField MFVec3f point []
CoordinateInterpolator {_INTERP}
  exposedField MFVec3f keyValue []
  eventOut MFVec3f value_changed
Cylinder
  field SFBool bottom TRUE
  field SFFloat height 2
  field SFFloat radius 1
  field SFBool side TRUE
  field SFBool top TRUE
CylinderSensor
  exposedField SFBool autoOffset TRUE
  exposedField SFFloat diskAngle 0.262
  exposedField SFBool enabled TRUE
  exposedField SFFloat maxAngle -1
  exposedField SFFloat minAngle 0
  exposedField SFFloat offset 0
  eventOut SFBool isActive
  eventOut SFRotation rotation_changed
  eventOut SFVec3f trackPoint_changed
DirectionalLight
  exposedField SFFloat ambientIntensity 0
  exposedField SFColor color 1 1 1
  exposedField SFVec3f direction 0 0 -1
  exposedField SFFloat intensity 1
  exposedField SFBool on TRUE
ElevationGrid
  eventIn MFFloat set_height
  exposedField SFNode color NULL
  exposedField SFNode normal NULL
  exposedField SFNode texCoord NULL
  field MFFloat height []
  field SFBool ccw TRUE
  field SFBool colorPerVertex TRUE
  field SFFloat creaseAngle 0
  field SFBool normalPerVertex TRUE
  field SFBool solid TRUE
  field SFInt32 xDimension 0
  field SFFloat xSpacing 1
  field SFInt32 zDimension 0
  field SFFloat zSpacing 1
Extrusion
  eventIn MFVec2f set_crossSection
  eventIn MFRotation set_orientation
  eventIn MFVec2f set_scale
  eventIn MFVec3f set_spine
  field SFBool beginCap TRUE
  field SFBool ccw TRUE
  field SFBool convex TRUE
  field SFFloat creaseAngle 0
  field MFVec2f crossSection [1 1 1 -1 -1 -1 -1 1 1 1]
  field SFBool endCap TRUE
  field MFRotation orientation [0 0 1 0]
  field MFVec2f scale [1 1]
  field SFBool solid TRUE
  field MFVec3f spine [0 0 0 0 1 0]
Fog
  exposedField SFColor color 1 1 1
  exposedField SFString fogType "LINEAR"
  exposedField SFFloat visibilityRange 0
  eventIn SFBool set_bind
  eventOut SFBool isBound
FontStyle
  field MFString family ["SERIF"]
  field SFBool horizontal TRUE
  field MFString justify ["BEGIN"]
  field SFString language ""
  field SFBool leftToRight TRUE
  field SFFloat size 1
  field SFFloat spacing 1
  field SFString style "PLAIN"
  field SFBool topToBottom TRUE
Group {_GROUP}
ImageTexture
  exposedField MFString url []
  field SFBool repeatS TRUE
  field SFBool repeatT TRUE
IndexedFaceSet
  eventIn MFInt32 set_colorIndex
  eventIn MFInt32 set_coordIndex
  eventIn MFInt32 set_normalIndex
  eventIn MFInt32 set_texCoordIndex
  exposedField SFNode color NULL
  exposedField SFNode coord NULL
  exposedField SFNode normal NULL
  exposedField SFNode texCoord NULL
  field SFBool ccw TRUE
  field MFInt32 colorIndex []
  field SFBool colorPerVertex TRUE
  field SFBool convex TRUE
  field MFInt32 coordIndex []
  field SFFloat creaseAngle 0
  field MFInt32 normalIndex []
  field SFBool normalPerVertex TRUE
  field SFBool solid TRUE
  field MFInt32 texCoordIndex []
IndexedLineSet
  eventIn MFInt32 set_colorIndex
  eventIn MFInt32 set_coordIndex
  exposedField SFNode color NULL
  exposedField SFNode coord NULL
  field MFInt32 colorIndex []
  field SFBool colorPerVertex TRUE
  field MFInt32 coordIndex []
Inline
  exposedField MFString url []
  field SFVec3f bboxCenter 0 0 0
  field SFVec3f bboxSize -1 -1 -1
LOD
  exposedField MFNode level []
  field SFVec3f center 0 0 0
  field MFFloat range []
Material
  exposedField SFFloat ambientIntensity 0.2
  exposedField SFColor diffuseColor 0.8 0.8 0.8
  exposedField SFColor emissiveColor 0 0 0
  exposedField SFFloat shininess 0.2
  exposedField SFColor specularColor 0 0 0
  exposedField SFFloat transparency 0
MovieTexture
  exposedField SFBool loop FALSE
  exposedField SFFloat speed 1
  exposedField SFTime startTime 0
  exposedField SFTime stopTime 0
  exposedField MFString url []
  field SFBool repeatS TRUE
  field SFBool repeatT TRUE
  eventOut SFTime duration_changed
  eventOut SFBool isActive
NavigationInfo
  eventIn SFBool set_bind
  exposedField MFFloat avatarSize [0.25 1.6 0.75]
  exposedField SFBool headlight TRUE
  exposedField SFFloat speed 1
  exposedField MFString type ["WALK" "ANY"]
  exposedField SFFloat visibilityLimit 0
  eventOut SFBool isBound
Normal
  exposedField MFVec3f vector []
NormalInterpolator {_INTERP}
  exposedField MFVec3f keyValue []
  eventOut MFVec3f value_changed
OrientationInterpolator {_INTERP}
  exposedField MFRotation keyValue []
  eventOut SFRotation value_changed
PixelTexture
  exposedField SFImage image 0 0 0
  field SFBool repeatS TRUE
  field SFBool repeatT TRUE
PlaneSensor
  exposedField SFBool autoOffset TRUE
  exposedField SFBool enabled TRUE
  exposedField SFVec2f maxPosition -1 -1
  exposedField SFVec2f minPosition 0 0
  exposedField SFVec3f offset 0 0 0
  eventOut SFBool isActive
  eventOut SFVec3f trackPoint_changed
  eventOut SFVec3f translation_changed
PointLight
  exposedField SFFloat ambientIntensity 0
  exposedField SFVec3f attenuation 1 0 0
  exposedField SFColor color 1 1 1
  exposedField SFFloat intensity 1
  exposedField SFVec3f location 0 0 0
  exposedField SFBool on TRUE
  exposedField SFFloat radius 100
PointSet
  exposedField SFNode color NULL
  exposedField SFNode coord NULL
PositionInterpolator {_INTERP}
  exposedField MFVec3f keyValue []
  eventOut SFVec3f value_changed
ProximitySensor
  exposedField SFVec3f center 0 0 0
  exposedField SFVec3f size 0 0 0
  exposedField SFBool enabled TRUE
  eventOut SFBool isActive
  eventOut SFVec3f position_changed
  eventOut SFRotation orientation_changed
  eventOut SFTime enterTime
  eventOut SFTime exitTime
ScalarInterpolator {_INTERP}
  exposedField MFFloat keyValue []
  eventOut SFFloat value_changed
Script
  exposedField MFString url []
  field SFBool directOutput FALSE
  field SFBool mustEvaluate FALSE
Shape
  exposedField SFNode appearance NULL
  exposedField SFNode geometry NULL
Sound
  exposedField SFVec3f direction 0 0 1
  exposedField SFFloat intensity 1
  exposedField SFVec3f location 0 0 0
  exposedField SFFloat maxBack 10
  exposedField SFFloat maxFront 10
  exposedField SFFloat minBack 1
  exposedField SFFloat minFront 1
  exposedField SFFloat priority 0
  exposedField SFNode source NULL
  field SFBool spatialize TRUE
Sphere
  field SFFloat radius 1
SphereSensor
  exposedField SFBool autoOffset TRUE
  exposedField SFBool enabled TRUE
  exposedField SFRotation offset 0 1 0 0
  eventOut SFBool isActive
  eventOut SFRotation rotation_changed
  eventOut SFVec3f trackPoint_changed
SpotLight
  exposedField SFFloat ambientIntensity 0
  exposedField SFVec3f attenuation 1 0 0
  exposedField SFFloat beamWidth 1.570796
  exposedField SFColor color 1 1 1
  exposedField SFFloat cutOffAngle 0.785398
  exposedField SFVec3f direction 0 0 -1
  exposedField SFFloat intensity 1
  exposedField SFVec3f location 0 0 0
  exposedField SFBool on TRUE
  exposedField SFFloat radius 100
Switch
  exposedField MFNode choice []
  exposedField SFInt32 whichChoice -1
Text
  exposedField MFString string []
  exposedField SFNode fontStyle NULL
  exposedField MFFloat length []
  exposedField SFFloat maxExtent 0
TextureCoordinate
  exposedField MFVec2f point []
TextureTransform
  exposedField SFVec2f center 0 0
  exposedField SFFloat rotation 0
  exposedField SFVec2f scale 1 1
  exposedField SFVec2f translation 0 0
TimeSensor
  exposedField SFTime cycleInterval 1
  exposedField SFBool enabled TRUE
  exposedField SFBool loop FALSE
  exposedField SFTime startTime 0
  exposedField SFTime stopTime 0
  eventOut SFTime cycleTime
  eventOut SFFloat fraction_changed
  eventOut SFBool isActive
  eventOut SFTime time
TouchSensor
  exposedField SFBool enabled TRUE
  eventOut SFVec3f hitNormal_changed
  eventOut SFVec3f hitPoint_changed
  eventOut SFVec2f hitTexCoord_changed
  eventOut SFBool isActive
  eventOut SFBool isOver
  eventOut SFTime touchTime
Transform
  eventIn MFNode addChildren
  eventIn MFNode removeChildren
  exposedField SFVec3f center 0 0 0
  exposedField MFNode children []
  exposedField SFRotation rotation 0 0 1 0
  exposedField SFVec3f scale 1 1 1
  exposedField SFRotation scaleOrientation 0 0 1 0
  exposedField SFVec3f translation 0 0 0
  field SFVec3f bboxCenter 0 0 0
  field SFVec3f bboxSize -1 -1 -1
Viewpoint
  eventIn SFBool set_bind
  exposedField SFFloat fieldOfView 0.785398
  exposedField SFBool jump TRUE
  exposedField SFRotation orientation 0 0 1 0
  exposedField SFVec3f position 0 0 10
  field SFString description ""
  eventOut SFTime bindTime
  eventOut SFBool isBound
VisibilitySensor
  exposedField SFVec3f center 0 0 0
  exposedField SFBool enabled TRUE
  exposedField SFVec3f size 0 0 0
  eventOut SFTime enterTime
  eventOut SFTime exitTime
  eventOut SFBool isActive
WorldInfo
  field MFString info []
  field SFString title ""
"""

# MPEG-4 face nodes (MPEG4-FBA.md §5.2); "type/NDT" gives the BIFS node data type of node fields.
_FACE = """
Face
  exposedField SFNode/SFFAPNode fap NULL
  exposedField SFNode/SFFDPNode fdp NULL
  exposedField SFNode/SFFITNode fit NULL
  exposedField SFNode/SFAudioNode ttsSource NULL
  exposedField MFNode/MF3DNode renderedFace []
FDP
  exposedField SFNode/SFCoordinateNode featurePointsCoord NULL
  exposedField SFNode/SFTextureCoordinateNode textureCoord NULL
  exposedField MFNode/MFFaceDefTablesNode faceDefTables []
  exposedField MFNode/MF3DNode faceSceneGraph []
  field SFBool useOrthoTexture FALSE
FaceDefTables
  field SFInt32 fapID 1 1..68
  field SFInt32 highLevelSelect 1
  exposedField MFNode/MFFaceDefMeshNode faceDefMesh []
  exposedField MFNode/MFFaceDefTransformNode faceDefTransform []
FaceDefMesh
  field SFNode/SF3DNode faceSceneGraphNode NULL
  field MFInt32 intervalBorders []
  field MFInt32 coordIndex []
  field MFVec3f displacements []
FaceDefTransform
  field SFNode/SF3DNode faceSceneGraphNode NULL
  field SFInt32 fieldId 1
  field SFRotation rotationDef 0 0 1 0
  field SFVec3f scaleDef 1 1 1
  field SFVec3f translationDef 0 0 0
FIT
  exposedField MFInt32 FAPs [] -1..68
  exposedField MFInt32 Graph [] 0..68
  exposedField MFInt32 numeratorExp [] 0..15
  exposedField MFInt32 denominatorExp [] 0..15
  exposedField MFInt32 numeratorImpulse [] 0..1023
  exposedField MFInt32 numeratorTerms [] 0..10
  exposedField MFInt32 denominatorTerms [] 0..10
  exposedField MFFloat numeratorCoefs []
  exposedField MFFloat denominatorCoefs []
Viseme
  exposedField SFInt32 viseme_select1 0 0..14
  exposedField SFInt32 viseme_select2 0 0..14
  exposedField SFInt32 viseme_blend 0 0..63
  exposedField SFBool viseme_def FALSE
Expression
  exposedField SFInt32 expression_select1 0 0..6
  exposedField SFInt32 expression_intensity1 0 0..63
  exposedField SFInt32 expression_select2 0 0..6
  exposedField SFInt32 expression_intensity2 0 0..63
  exposedField SFBool init_face FALSE
  exposedField SFBool expression_def FALSE
"""

# BIFS nodes GPAC's BT writer commonly emits around a face scene.
_BIFS = """
OrderedGroup
  eventIn MFNode addChildren
  eventIn MFNode removeChildren
  exposedField MFNode children []
  exposedField MFFloat order []
"""

#: FAP node field aliases accepted unless ``strict_bifs`` (D17): alias → GPAC field name
FAP_FIELD_ALIASES: dict[str, str] = {
    "raise_b_lip_lm": "lower_b_lip_lm",        # FAP 10
    "raise_b_lip_rm": "lower_b_lip_rm",        # FAP 11
    "stretch_l_cornerlip_o": "stretch_l_cornerlip",  # FAP 53
    "stretch_r_cornerlip_o": "stretch_r_cornerlip",  # FAP 54
    "raise_l_cornerlib_o": "raise_l_cornerlip_o",    # FAP 59 (IM1 spelling)
}
#: other per-node field aliases (D17): node type → alias → field name
FIELD_ALIASES: dict[str, dict[str, str]] = {
    "FAP": FAP_FIELD_ALIASES,
    "FDP": {"textureCoords": "textureCoord"},
}

#: the NDTs whose members the parser checks (node-valued fields of face nodes)
FACE_NDTS: dict[str, str] = {
    "SFFAPNode": "FAP", "SFFDPNode": "FDP", "SFFITNode": "FIT", "SFFaceDefTablesNode": "FaceDefTables",
    "SFFaceDefMeshNode": "FaceDefMesh", "SFFaceDefTransformNode": "FaceDefTransform",
    "SFVisemeNode": "Viseme", "SFExpressionNode": "Expression", "SFCoordinateNode": "Coordinate",
    "SFTextureCoordinateNode": "TextureCoordinate",
}

_NUM = re.compile(r"[^\s\[\]]+")
_STR = re.compile(r'"((?:[^"\\]|\\.)*)"')


def parse_default(ftype: str, text: str) -> Any:
    """Convert a default written as VRML text (as in the table above) to the value representation."""
    text = text.strip()
    if ftype in ("SFNode",):
        return None
    if ftype == "MFNode":
        return []
    if ftype == "SFBool":
        return text == "TRUE"
    if ftype == "SFString":
        m = _STR.fullmatch(text)
        return m.group(1) if m else ""
    if ftype == "MFString":
        return [m.group(1) for m in _STR.finditer(text)]
    if ftype == "SFImage":
        w, h, c = (int(t) for t in text.split()[:3])
        return SFImage(w, h, c, np.zeros(0, np.int64))
    if ftype == "SFInt32":
        return None if text in ("", "+I") else int(text)
    nums = [float(t) for t in _NUM.findall(text)]
    n = ARITY[ftype]
    if ftype == "MFInt32":
        return np.array(nums, dtype=np.int64)
    if ftype.startswith("MF"):
        arr = np.array(nums, dtype=np.float64)
        return arr if n == 1 else arr.reshape(-1, n)
    if n == 1:
        return nums[0] if nums else 0.0
    return np.array(nums, dtype=np.float64)


_LINE = re.compile(r"(\w+)\s+(\w+)(?:/(\w+))?\s+(\w+)\s*(.*)")
_BOUNDS = re.compile(r"(.*?)\s*(-?\d+)\.\.(-?\d+)$")


def _load(text: str, table: dict[str, dict[str, FieldSpec]]) -> None:
    node: dict[str, FieldSpec] | None = None
    for raw in text.splitlines():
        if not raw.strip():
            continue
        if not raw[0].isspace():
            name = raw.split()[0]
            node = table.setdefault(name, {})
            rest = raw[len(name):]
            if rest.strip():
                _load(rest, {name: node})
            continue
        assert node is not None
        m = _LINE.fullmatch(raw.strip())
        assert m, raw
        access, ftype, ndt, fname, default = m.groups()
        bounds = None
        b = _BOUNDS.fullmatch(default)
        if b and ftype in ("SFInt32", "MFInt32"):
            default, bounds = b.group(1), (int(b.group(2)), int(b.group(3)))
        node[fname] = FieldSpec(fname, ftype, parse_default(ftype, default), access, ndt, bounds)


def _fap_node() -> dict[str, FieldSpec]:
    from .. import spec

    fields = {"viseme": FieldSpec("viseme", "SFNode", None, "exposedField", "SFVisemeNode"),
              "expression": FieldSpec("expression", "SFNode", None, "exposedField", "SFExpressionNode")}
    for f in spec.faps()[2:]:
        fields[f.bifs_name] = FieldSpec(f.bifs_name, "SFInt32", FAP_NOT_SET, "exposedField")
    return fields


def _build() -> dict[str, dict[str, FieldSpec]]:
    table: dict[str, dict[str, FieldSpec]] = {}
    _load(_VRML97, table)
    _load(_FACE, table)
    _load(_BIFS, table)
    table["FAP"] = _fap_node()
    return dict(sorted(table.items()))


#: node type → field name → FieldSpec (in interface order)
NODE_SPECS: dict[str, dict[str, FieldSpec]] = _build()

#: VRML97 node types (the 54 of ISO/IEC 14772-1)
VRML97_NODES: frozenset[str] = frozenset(n for n in NODE_SPECS if n not in {
    "Face", "FDP", "FAP", "FIT", "FaceDefTables", "FaceDefMesh", "FaceDefTransform", "Viseme", "Expression",
    "OrderedGroup"})
FACE_NODES: tuple[str, ...] = ("Face", "FDP", "FAP", "FIT", "FaceDefTables", "FaceDefMesh",
                               "FaceDefTransform", "Viseme", "Expression")


@lru_cache(maxsize=None)
def fap_field_number(name: str) -> int | None:
    """FAP number (3..68) of a FAP-node field name (GPAC name or D17 alias), else None."""
    from .. import spec

    name = FAP_FIELD_ALIASES.get(name, name)
    for f in spec.faps()[2:]:
        if f.bifs_name == name:
            return f.id
    return None


def interface(node_type: str, proto: Any = None) -> dict[str, FieldSpec]:
    """The field table of a built-in node type or of a PROTO/Script declaration (``proto.fields``)."""
    if proto is not None:
        return proto.fields
    try:
        return NODE_SPECS[node_type]
    except KeyError:
        raise KeyError(f"unknown node type {node_type!r}") from None


def field_spec(node_type: str, field: str, proto: Any = None) -> FieldSpec:
    table = interface(node_type, proto)
    try:
        return table[field]
    except KeyError:
        raise KeyError(f"{node_type} has no field {field!r}") from None


def field_type(node_type: str, field: str, proto: Any = None) -> str:
    """VRML field type name of ``node_type.field`` (e.g. ``"MFVec3f"``); KeyError if unknown."""
    return field_spec(node_type, field, proto).type


def copy_value(value: Any) -> Any:
    """A copy of a field value that shares no mutable state (nodes are shared, as in USE)."""
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, list):
        return list(value)
    if isinstance(value, SFImage):
        return SFImage(value.width, value.height, value.components, value.pixels.copy())
    return value


def default_value(node_type: str, field: str, proto: Any = None) -> Any:
    """A fresh copy of the field's default (KeyError for an unknown node type or field).

    For PROTO instances (``proto`` given) the default comes from the PROTO interface; for the FAP node's
    low-level fields it is ``None`` (+I, not set; D17).
    """
    return copy_value(field_spec(node_type, field, proto).default)


__all__ = ["FieldSpec", "NODE_SPECS", "VRML97_NODES", "FACE_NODES", "FAP_NOT_SET", "FAP_FIELD_ALIASES",
           "FIELD_ALIASES", "FACE_NDTS", "ARITY", "FIELD_TYPES", "default_value", "field_type", "field_spec",
           "interface", "parse_default", "copy_value", "fap_field_number"]
