"""simplify_scene on the default model: the tables stay valid (D2), the feature points stay on the mesh, and
the decoded feature points match the full model."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa import spec

import fast_simplification  # noqa: F401  (required dependency)


@pytest.fixture(scope="module")
def full():
    from mpeg4fa.model import default_model_path
    from mpeg4fa.scene import load

    return load(default_model_path())


@pytest.fixture(scope="module")
def small(full):
    from mpeg4fa.authoring import simplify_scene

    return simplify_scene(full, 3000, uv=True)


def _skin(scene):
    return next(n for n in scene.find("IndexedFaceSet") if n.def_name == "Skin")


def _fp_positions(model, faps, P):
    """Decoded positions of the feature points that are mesh vertices (matched at neutral)."""
    from mpeg4fa.animate import deform_frame

    neutral = [np.asarray(a, float) for a in deform_frame(model, {})]
    moved = [np.asarray(a, float) for a in deform_frame(model, faps)]
    out = {}
    for k, p in enumerate(P):
        for mi, V in enumerate(neutral):
            d = np.linalg.norm(V - p, axis=1)
            i = int(np.argmin(d))
            if d[i] < 1e-3:
                out[k] = moved[mi][i]
                break
    return out


def test_sizes_and_validity(full, small):
    from mpeg4fa.model import FaceModel

    n = len(_skin(small).get("coord").get("point"))
    assert 2500 <= n <= 3300
    assert len(_skin(full).get("coord").get("point")) > 3 * n
    FaceModel.from_scene(small)                         # D2/D4 checks of the decoder pass
    for t in small.find("FaceDefTables"):
        for m in t.get("faceDefMesh"):
            ci = np.asarray(m.get("coordIndex"))
            target = m.get("faceSceneGraphNode")
            if target.type == "Shape":  # the BIFS-typed form (D18)
                target = target.get("geometry")
            npts = len(target.get("coord").get("point"))
            assert ci.size == 0 or (ci.min() >= 0 and ci.max() < npts and len(np.unique(ci)) == len(ci))
            assert len(m.get("displacements")) == len(ci) * (len(m.get("intervalBorders")) - 1)
    skin = _skin(small)
    tc = skin.get("texCoord")
    assert tc is not None and len(skin.get("texCoordIndex")) == len(skin.get("coordIndex"))


def test_feature_points_stay_on_the_mesh_and_move_alike(full, small):
    from mpeg4fa.model import FaceModel

    P = np.asarray(small.find("FDP")[0].get("featurePointsCoord").get("point"))
    mf, ms = FaceModel.from_scene(full), FaceModel.from_scene(small)
    for faps in ({}, {3: 300, 5: -300, 52: -300}, {19: 1024, 22: 300}, {"viseme": (10, 0, 63)},
                 {"expression": (1, 63, 0, 0)}, {31: 200, 59: 150}):
        a, b = _fp_positions(mf, faps, P), _fp_positions(ms, faps, P)
        # every feature point but 7.1 (top of the spine, not on a mesh) is a vertex of both models
        assert set(b) == set(a) and len(a) == 83
        err = max(float(np.linalg.norm(a[k] - b[k])) for k in a)
        assert err < 0.05, (faps, err)
    assert spec.fdp_index("7.1") not in _fp_positions(ms, {}, P)


def test_simplify_refuses_bad_input(full):
    from mpeg4fa.authoring import simplify_scene
    from mpeg4fa.errors import ValidationError
    from mpeg4fa.scene.nodes import Node, Scene

    with pytest.raises(ValidationError, match="no Face"):
        simplify_scene(Scene(roots=[Node("Group", {"children": []})]), 1000)
    with pytest.raises(ValidationError, match="too small"):
        simplify_scene(full, 2)
