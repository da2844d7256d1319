"""The node-spec table as text (the data :mod:`.nodespec` loads): one block per node type, one
``access type[/NDT] name default [lo..hi]`` line per field (defaults as VRML text).  VRML97 nodes
(ISO/IEC 14772-1), the MPEG-4 face nodes (MPEG4-FBA.md §5.2) and the BIFS OrderedGroup."""

# --- the table, as text: "access type name default" per line (default as VRML text) ----------------------
GROUP = """
  eventIn MFNode addChildren
  eventIn MFNode removeChildren
  exposedField MFNode children []
  field SFVec3f bboxCenter 0 0 0
  field SFVec3f bboxSize -1 -1 -1
"""
INTERP = """
  eventIn SFFloat set_fraction
  exposedField MFFloat key []
"""

VRML97 = f"""
Anchor {GROUP}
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
Billboard {GROUP}
  exposedField SFVec3f axisOfRotation 0 1 0
Box
  field SFVec3f size 2 2 2
Collision {GROUP}
  exposedField SFBool collide TRUE
  field SFNode proxy NULL
  eventOut SFTime collideTime
Color
  exposedField MFColor color []
ColorInterpolator {INTERP}
  exposedField MFColor keyValue []
  eventOut SFColor value_changed
Cone
  field SFFloat bottomRadius 1
  field SFFloat height 2
  field SFBool side TRUE
  field SFBool bottom TRUE
Coordinate
  exposedField MFVec3f point []
CoordinateInterpolator {INTERP}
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
Group {GROUP}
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
NormalInterpolator {INTERP}
  exposedField MFVec3f keyValue []
  eventOut MFVec3f value_changed
OrientationInterpolator {INTERP}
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
PositionInterpolator {INTERP}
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
ScalarInterpolator {INTERP}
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
FACE = """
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
BIFS = """
OrderedGroup
  eventIn MFNode addChildren
  eventIn MFNode removeChildren
  exposedField MFNode children []
  exposedField MFFloat order []
"""
