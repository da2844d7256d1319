"""Mesh + landmark import (the MediaPipe canonical face mesh with the built-in map) through authoring."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mpeg4fa import decode, spec
from mpeg4fa.errors import ParseError, ValidationError
from mpeg4fa.fap import read_fap
from mpeg4fa.importers.landmarks import MEDIAPIPE_VERTEX, landmark_points, load_mesh, read_map
from mpeg4fa.model import FaceModel


@pytest.fixture(scope="module")
def mediapipe(realdata):
    return realdata / "mediapipe" / "canonical_face_model.obj"


@pytest.fixture(scope="module")
def imported(mediapipe, tmp_path_factory):
    from mpeg4fa.cli import main
    from mpeg4fa.scene import load

    out = tmp_path_factory.mktemp("mp") / "mp.wrl"
    assert main(["import", "obj", str(mediapipe), "-o", str(out), "--json"]) == 0
    return FaceModel.from_scene(load(out))


def test_mesh_and_points(mediapipe):
    V, F = load_mesh(mediapipe)
    assert V.shape == (468, 3) and F.shape == (898, 3)  # realdata README
    pts, estimated = landmark_points(V, F)
    assert np.isfinite(pts).all() and len(estimated) == 84 - len(MEDIAPIPE_VERTEX)
    # +x is the face's left in the canonical mesh as in MPEG-4: ES0 and MW0 positive (D1)
    assert pts[spec.fdp_index("3.5"), 0] - pts[spec.fdp_index("3.6"), 0] > 0
    assert np.allclose(pts[spec.fdp_index("2.1")], V[152]) and np.allclose(pts[spec.fdp_index("9.3")], V[1])


def test_imported_model_animates(imported, realdata):
    m = imported
    for f in (3, 4, 5, 6, 7, 12, 13, 31, 32, 33, 34, 35, 36, 39, 40, 41, 42, 51, 52, 53, 54, 59, 60):
        assert m.has_table(f), f
    neutral = m.neutral_points()[0]
    chin = int(np.argmin(np.linalg.norm(neutral - m.feature_points[spec.fdp_index("2.1")], axis=1)))
    moved = m.deform({3: 512})[0][chin] - neutral[chin]
    assert moved[1] < -0.2 * 512 * m.fapu["MNS0"] / 1024  # jaw open drops the chin (FAP 3 is "down")
    for name in ("xface/anger.fap", "vreng/jag.fap"):
        anim = decode(m, read_fap(realdata / name))
        assert np.isfinite(anim.meshes[0].points).all()


def test_map_files(tmp_path):
    p = tmp_path / "m.json"
    p.write_text(json.dumps({"2.1": 3, "3.5": [1, 2, 3]}))
    verts, pos = read_map(p)
    assert verts == {"2.1": 3} and pos["3.5"].tolist() == [1, 2, 3]
    t = tmp_path / "m.toml"
    t.write_text('"2.1" = 3\n')
    assert read_map(t)[0] == {"2.1": 3}
    p.write_text('{"2.1": "x"}')
    with pytest.raises(ParseError, match="vertex index or"):
        read_map(p)
    p.write_text('{"2.1": 3,')
    with pytest.raises(ParseError) as e:
        read_map(p)
    assert e.value.lineno == 1
    p.write_text('{"99.9": 3}')
    with pytest.raises(ValidationError, match="unknown feature point"):
        read_map(p)
