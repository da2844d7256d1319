"""Xface FDP import: the XML reader on the real alice.fdp, and the whole import on a mesh + FDP made here in
Xface's layout, with the raised-cosine residual bounded (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.errors import ParseError
from mpeg4fa.importers.xface import import_xface, influence_weights, parse_fdp, read_fdp, residual
from mpeg4fa.model import FaceModel


def test_reads_alice(realdata):
    fdp = read_fdp(realdata / "xface" / "alice.fdp")
    # realdata README: FAPU ENS0=51 ES0=69 IRISD0=16 MNS0=30 MW0=50, 35 <fdp>, 43 influences, Rest = alice.wrl
    assert fdp.fapu == {"ENS0": 51, "ES0": 69, "IRISD0": 16, "MNS0": 30, "MW0": 50}
    assert len(fdp.points) == 35 and sum(len(p.influences) for p in fdp.points) == 43
    assert fdp.rest_file == "alice.wrl" and fdp.binds["alice.wrl_1"]["item"] == "LeftEye"
    by = {}
    for p in fdp.points:
        by.setdefault(p.name, []).append(p)
    assert [p.submesh for p in by["2.1"]] == ["alice.wrl_3", "alice.wrl_5"]
    # zero-based fap attribute: FP 2.1 fap="2" is FAP 3 open_jaw; FP 4.1 fap 30/36 -> FAPs 31, 37
    assert [i.fap for i in by["2.1"][0].influences] == [3]
    assert sorted(i.fap for i in by["4.1"][0].influences) == [31, 37]
    # FPs 8.7/8.8 write 57/58: read one-based (FAPs 57/58 raise_b_lip_lm_o/rm_o) and reported
    assert [i.fap for i in by["8.7"][0].influences] == [57]
    assert [i.fap for i in by["8.8"][0].influences] == [58]
    assert any("8.7" in n for n in fdp.notes)
    assert len(by["2.1"][0].region) > 50 and by["2.1"][0].index == 2395
    assert {e[1] for e in fdp.entities} == {"Expression", "Modifier", "Viseme"} and len(fdp.entities) == 29


def _grid(n=21, size=100.0):
    xs = np.linspace(-size / 2, size / 2, n)
    V = np.array([(x, y, 0.0) for y in xs for x in xs])
    F = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            F += [(a, a + 1, a + n + 1), (a, a + n + 1, a + n)]
    return V, np.array(F)


def _write_case(tmp_path):
    V, F = _grid()
    eye = V[:63] * 0.05 + np.array([17.25, 25, 5])
    eye_faces = F[(F < 63).all(axis=1)]
    def ifs(P, T):
        pts = ", ".join(" ".join(repr(float(c)) for c in p) for p in P)
        idx = " ".join(f"{a} {b} {c} -1" for a, b, c in T)
        return f"Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ {pts} ] }} coordIndex [ {idx} ] }} }}"
    (tmp_path / "face.wrl").write_text("#VRML V2.0 utf8\n" + ifs(V, F) + "\n" + ifs(eye, eye_faces) + "\n")
    near = lambda x, y: int(np.argmin(np.hypot(V[:, 0] - x, V[:, 1] - y)))
    placed = {"3.1": (17.5, 30), "3.3": (17.5, 25), "3.5": (17.5, 27.5), "3.6": (-17.5, 27.5), "9.15": (0, 0),
              "2.2": (0, -15), "2.3": (0, -20), "8.3": (15, -15), "8.4": (-15, -15), "2.1": (0, -40),
              "4.1": (10, 40)}
    region = lambda c: " ".join(str(i) for i in np.nonzero(np.hypot(V[:, 0] - c[0], V[:, 1] - c[1]) < 20)[0]) + " "
    fdps = []
    for name, xy in placed.items():
        infl = ""
        if name == "2.1":
            infl = '<influence fap="2" type="RaisedCosInfluenceSph" weight="1"/>'
        elif name == "2.2":
            infl = ('<influence fap="3" type="RaisedCosInfluenceWaveY" weight="0.5"/>'
                    '<influence fap="16" type="RaisedCosInfluenceSph" weight="-0.2"/>')
        elif name == "4.1":
            infl = '<influence fap="30" type="RaisedCosInfluenceWaveX" weight="0.8"/>'
        fdps.append(f'<fdp affects="face.wrl_0" index="{near(*xy)}" name="{name}"><indices>{region(xy)}</indices>'
                    f"{infl}</fdp>")
    (tmp_path / "face.fdp").write_text(
        '<?xml version="1.0"?>\n<xfdp><head><file version="0.2"/><fapu ENS0="27.5" ES0="35" IRISD0="5" '
        'MNS0="15" MW0="30"/></head><source><entity alias="Rest" category="Expression">'
        '<mesh file="face.wrl" format="wrl"/><bind item="LeftEye" submesh="face.wrl_1"/></entity></source>\n'
        + "\n".join(fdps) + "\n</xfdp>\n")
    return V


def test_whole_import_residual(tmp_path):
    V = _write_case(tmp_path)
    imp = import_xface(tmp_path / "face.fdp")
    model = FaceModel.from_scene(imp.scene, fapu=imp.fdp.fapu)
    assert len(model.meshes) == 2 and model.meshes[1].name == "LeftEye"
    assert model.has_table(3) and model.has_table(4) and model.has_table(17) and model.has_table(31)
    for values in ({3: 512}, {4: -300, 17: 200}, {31: 150, 3: -100}):
        assert residual(imp, values) < 1e-4  # float32 decode output vs float64 direct evaluation
    from mpeg4fa.scene import save
    from mpeg4fa.validate import validate

    save(imp.scene, tmp_path / "imported.wrl")  # what `mpeg4fa import xface` writes: BIFS-typed (D18)
    assert not [f for f in validate(tmp_path / "imported.wrl", strict_bifs=True, motion=False)
                if f.code.startswith(("BIF", "SYN"))]
    # an independent check of the model: FAP 3 = 512 drops the chin vertex (weight 1, w = 1 at the point) by
    # 512 × MNS0 / 1024 = 7.5 units
    chin = int(np.argmin(np.hypot(V[:, 0], V[:, 1] + 40)))
    moved = model.deform({3: 512})[0][chin] - V[chin]
    assert moved == pytest.approx([0, -7.5, 0], abs=1e-5)


def test_raised_cosine_weights():
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 2, 0]], float)
    w = influence_weights(V, V[0], np.arange(4), "RaisedCosInfluenceSph")
    assert w == pytest.approx([1.0, 0.5 * (1 + np.cos(np.pi / 2)), 0.0, 0.0])
    wx = influence_weights(V, V[0], np.arange(4), "RaisedCosInfluenceWaveX")
    assert wx == pytest.approx([1.0, 0.5, 0.0, 1.0])  # vertex 3 has the same x


def test_decodes_real_xface_stream(tmp_path, realdata):
    _write_case(tmp_path)
    imp = import_xface(tmp_path / "face.fdp")
    from mpeg4fa import decode
    from mpeg4fa.fap import read_fap

    stream = read_fap(realdata / "xface" / "anger.fap")
    anim = decode(FaceModel.from_scene(imp.scene), stream)
    assert anim.n_frames == 108 and np.isfinite(anim.meshes[0].points).all()


@pytest.mark.parametrize("text,msg", [
    ("<xfdp><fdp name='2.1' index='x'/></xfdp>", "must be integers"),
    ("<xfdp><fdp name='99.1' index='0'/></xfdp>", "not an MPEG-4 feature point"),
    ("<xfdp><head><fapu ES0='-1'/></head></xfdp>", "must be a finite number > 0"),
    ("<xfdp><fdp name='2.1' index='0'><influence fap='2' type='Gauss' weight='1'/></fdp></xfdp>", "unknown influence"),
    ("<xfdp><fdp", "not well-formed"),
    ("<other/>", "expected an <xfdp>"),
])
def test_bad_fdp(text, msg):
    with pytest.raises(ParseError, match=msg):
        parse_fdp(text, "bad.fdp")
