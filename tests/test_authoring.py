"""Authoring pipeline on a synthetic head (an ellipsoid with the 84 feature points on its surface): recipes,
feature-point files, author(), the D1 checks, simplify with table remap, and the two CLI commands."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.errors import ValidationError

import igl  # noqa: F401  (a required dependency: imported, never skipped for)

RADII = np.array([72.0, 100.0, 85.0])
CENTRE = np.array([0.0, -10.0, 0.0])

# rough (x, y) of each feature point on the front of the face, mm (+x = the face's left); points of the back
# and sides are given as directions from the centre
FRONT = {
    "2.1": (0, -100), "2.2": (0, -64), "2.3": (0, -67), "2.4": (22, -65.5), "2.5": (-22, -65.5),
    "2.6": (11, -64.3), "2.7": (-11, -64.3), "2.8": (11, -66.8), "2.9": (-11, -66.8), "2.10": (0, -90),
    "2.11": (12, -95), "2.12": (-12, -95), "3.1": (31, 26), "3.2": (-31, 26), "3.3": (31, 14),
    "3.4": (-31, 14), "3.5": (31.5, 20), "3.6": (-31.5, 20), "3.7": (44, 20), "3.8": (-19, 20),
    "3.9": (31, 10), "3.10": (-31, 10), "3.11": (19, 20), "3.12": (-44, 20), "3.13": (31, 30),
    "3.14": (-31, 30), "4.1": (13, 36), "4.2": (-13, 36), "4.3": (31, 41), "4.4": (-31, 41),
    "4.5": (47, 36), "4.6": (-47, 36), "5.1": (38, -25), "5.2": (-38, -25), "5.3": (44, 0),
    "5.4": (-44, 0), "6.1": (0, -70), "6.2": (0, -72), "6.3": (8, -73), "6.4": (-8, -73),
    "8.1": (0, -58), "8.2": (0, -74), "8.3": (25, -65.5), "8.4": (-25, -65.5), "8.5": (12, -59),
    "8.6": (-12, -59), "8.7": (12, -73), "8.8": (-12, -73), "8.9": (-4, -57.5), "8.10": (4, -57.5),
    "9.1": (14, -28), "9.2": (-14, -28), "9.3": (0, -22), "9.4": (-7, -32), "9.5": (7, -32),
    "9.6": (-5, 16), "9.7": (5, 16), "9.8": (0, -61), "9.9": (0, -70), "9.10": (0, -64.5),
    "9.11": (0, -66), "9.12": (0, 0), "9.13": (6, -6), "9.14": (-6, -6), "9.15": (0, -33),
    "11.1": (0, 70), "11.2": (-48, 58), "11.3": (48, 58),
}
SIDE = {"7.1": (0, -0.9, -0.2), "2.13": (0.8, -0.6, 0.1), "2.14": (-0.8, -0.6, 0.1), "10.1": (1, 0.35, -0.2), "10.2": (-1, 0.35, -0.2), "10.3": (0.9, 0.1, -0.5),
        "10.4": (-0.9, 0.1, -0.5), "10.5": (1, -0.25, -0.15), "10.6": (-1, -0.25, -0.15),
        "10.7": (1, -0.2, 0), "10.8": (-1, -0.2, 0), "10.9": (1, 0.3, 0), "10.10": (-1, 0.3, 0),
        "11.4": (0, 1, 0), "11.5": (0, 1, 0), "11.6": (0, 0.1, -1)}


def _on_surface(direction):
    d = np.asarray(direction, float)
    t = 1.0 / np.sqrt(((d / RADII) ** 2).sum())
    return CENTRE + d * t


def _points() -> dict[str, np.ndarray]:
    out = {}
    for lab, (x, y) in FRONT.items():
        q = ((x - CENTRE[0]) / RADII[0]) ** 2 + ((y - CENTRE[1]) / RADII[1]) ** 2
        out[lab] = np.array([x, y, RADII[2] * np.sqrt(max(1 - q, 0.0))])
    for lab, d in SIDE.items():
        out[lab] = _on_surface(d)
    assert set(out) == set(spec.FEATURE_POINT_LABELS)
    return out


@pytest.fixture(scope="module")
def head():
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=5)
    V = np.asarray(m.vertices) * RADII + CENTRE
    return V, np.asarray(m.faces, np.int64), _points()


@pytest.fixture(scope="module")
def authored(head):
    from mpeg4fa.authoring import author

    V, F, P = head
    return author(V, F, P, name="Synth")


def _deform(model, faps):
    from mpeg4fa.animate import deform_frame

    return np.asarray(deform_frame(model, faps)[0], np.float64)


def test_recipes_cover_every_fap():
    from mpeg4fa.authoring.recipes import load_fap_recipes, load_highlevel

    rec = load_fap_recipes()
    assert sorted(rec) == list(range(3, 69))
    # mirrored recipes swap left and right feature points (spec mirror column)
    assert rec[7]["lead"] == "2.5" and rec[7]["partner"] == "8.4"
    assert rec[9]["lead"] == "2.7" and rec[9]["hat"] == ["2.2", "2.7", "2.5"]
    assert rec[32]["curve"] == ["4.2", "4.4", "4.6"]
    vis, exp = load_highlevel()
    assert sorted(vis) == list(range(1, 15)) and sorted(exp) == list(range(1, 7))
    assert vis[10][3] > 0 and vis[10][5] < 0       # aa: jaw open, lower lip down


def test_bad_recipes_are_reported(tmp_path):
    from mpeg4fa.authoring.recipes import load_fap_recipes

    p = tmp_path / "faps.toml"
    p.write_text("[fap.3]\nkind = 'jaw_rotate'\n", encoding="utf-8")
    with pytest.raises(ValidationError, match="no recipe for FAP 4"):
        load_fap_recipes(p)
    p.write_text("[fap.3\n", encoding="utf-8")
    with pytest.raises(ValidationError, match="invalid TOML"):
        load_fap_recipes(p)


def test_authored_scene_is_complete(authored, head):
    tables = authored.find("FaceDefTables")
    assert {t.get("fapID") for t in tables if t.get("fapID") >= 3} == set(range(3, 69))
    assert {t.get("highLevelSelect") for t in tables if t.get("fapID") == 1} == set(range(1, 15))
    assert {t.get("highLevelSelect") for t in tables if t.get("fapID") == 2} == set(range(1, 7))
    fdp = authored.find("FDP")[0]
    P = np.asarray(fdp.get("featurePointsCoord").get("point"))
    _, _, pts = head
    for fp in spec.feature_points():                                      # D12 order
        np.testing.assert_allclose(P[fp.fdp_index], pts[fp.label], atol=1e-4)


def test_authored_faps_move_their_points(authored, head):
    from mpeg4fa.model import FaceModel

    V, _, pts = head
    model = FaceModel.from_scene(authored)
    f = model.fapu
    assert abs(f["IRISD0"] - 12.0) < 1e-3 and abs(f["MW0"] - 50.0) < 1e-3          # D1 from the points
    neutral = _deform(model, {})
    for fap_id, lab, in ((51, "8.1"), (52, "8.2"), (31, "4.1"), (33, "4.3"), (39, "5.1"), (41, "5.3"),
                         (61, "9.1"), (63, "9.3"), (19, "3.1"), (21, "3.3"), (6, "2.4"), (65, "10.1")):
        fp = spec.fap(fap_id)
        unit = f[fp.units + "0"] / 1024.0
        i = int(np.argmin(np.linalg.norm(V - pts[lab], axis=1)))
        moved = _deform(model, {fap_id: 100})[i] - neutral[i]
        along = float(moved @ np.asarray(fp.direction))
        assert 0.5 * 100 * unit < along < 1.5 * 100 * unit, (fap_id, moved)
    # eyeball yaw without eyeball parts: the mesh around the pupil turns towards +x
    i = int(np.argmin(np.linalg.norm(V - pts["3.5"], axis=1)))
    assert (_deform(model, {23: 20000})[i] - neutral[i])[0] > 0.5


def test_round_trip_through_the_writers(authored, tmp_path):
    from mpeg4fa.model import FaceModel
    from mpeg4fa.scene import load, save

    for name in ("face.wrl", "face.bt"):
        save(authored, tmp_path / name)
        m = FaceModel.from_scene(load(tmp_path / name))
        assert len(m.meshes) == 1


def test_wrong_handedness_is_a_d1_error(head):
    from mpeg4fa.authoring import author

    V, F, P = head
    flipped = {k: v * np.array([-1.0, 1.0, 1.0]) for k, v in P.items()}
    with pytest.raises(ValidationError, match="ES0 = 3.5.x - 3.6.x"):
        author(V * np.array([-1.0, 1.0, 1.0]), F[:, ::-1], flipped)


def test_points_files(tmp_path, head):
    from mpeg4fa.authoring import load_points

    _, _, P = head
    j = tmp_path / "fp.json"
    data = {k: v.tolist() for k, v in P.items()}
    data["3.5"] = 17                                    # a vertex id
    j.write_text(json.dumps({"points": data}), encoding="utf-8")
    got = load_points(j)
    assert got["3.5"] == 17 and np.allclose(got["2.1"], P["2.1"])
    t = tmp_path / "fp.toml"
    t.write_text("[points]\n" + "\n".join(f'"{k}" = [{float(v[0])!r}, {float(v[1])!r}, {float(v[2])!r}]' for k, v in P.items()),
                 encoding="utf-8")
    assert np.allclose(load_points(t)["11.6"], P["11.6"])
    del data["9.15"]
    j.write_text(json.dumps({"points": data}), encoding="utf-8")
    with pytest.raises(ValidationError, match="missing: 9.15"):
        load_points(j)
    j.write_text('{"points": {"2.1": [1, 2]}}', encoding="utf-8")
    with pytest.raises(ValidationError, match="2.1: expected"):
        load_points(j)
    j.write_text('{"points": {"12.1": [1, 2, 3]}}', encoding="utf-8")
    with pytest.raises(ValidationError, match="unknown feature point"):
        load_points(j)
    j.write_text('{"points": ', encoding="utf-8")
    with pytest.raises(ValidationError) as ei:
        load_points(j)
    assert ei.value.location().startswith(str(j))


def test_author_rejects_bad_arrays(head):
    from mpeg4fa.authoring import author

    V, F, P = head
    with pytest.raises(ValidationError, match="outside"):
        author(V, F + len(V), P)
    bad = V.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValidationError, match="finite"):
        author(bad, F, P)
    pts = dict(P)
    pts["2.2"] = 10 ** 7
    with pytest.raises(ValidationError, match="vertex id"):
        author(V, F, pts)


def test_cli_author_and_simplify(tmp_path, head):
    import trimesh

    from mpeg4fa.cli import main

    V, F, P = head
    obj = tmp_path / "head.obj"
    trimesh.Trimesh(V, F, process=False).export(obj)
    fp = tmp_path / "fp.json"
    fp.write_text(json.dumps({"points": {k: v.tolist() for k, v in P.items()}}), encoding="utf-8")
    out = tmp_path / "face.wrl"
    assert main(["author", str(obj), "--points", str(fp), "-o", str(out)]) == 0
    assert out.is_file()
    small = tmp_path / "small.wrl"
    assert main(["simplify", str(out), "--target", "3000", "-o", str(small), "--uv"]) == 0
    from mpeg4fa.scene import load

    from mpeg4fa.validate import validate

    for p in (out, small):  # written in the BIFS-typed form: no node-type finding under --strict-bifs (D18)
        assert not [f for f in validate(p, strict_bifs=True, motion=False) if f.code.startswith(("BIF", "SYN"))]
    sc = load(small)
    ifs = sc.find("IndexedFaceSet")[0]
    assert len(ifs.get("coord").get("point")) <= 3300
    assert ifs.get("texCoord") is not None
    # a missing mesh is a clean error (exit 2), no output written
    assert main(["author", str(tmp_path / "nope.obj"), "--points", str(fp), "-o", str(tmp_path / "x.wrl")]) == 2
    assert not (tmp_path / "x.wrl").exists()


def _d3(P, borders, D, s):
    """Independent D3 integral (extrapolate) for one vertex: D (N-1, 3)."""
    b = np.asarray(borders, float)
    lo = b[:-1].copy()
    hi = b[1:].copy()
    lo[0], hi[-1] = -np.inf, np.inf
    out = np.zeros(3)
    for j in range(len(D)):
        if P >= 0:
            ell = max(0.0, min(P, hi[j]) - max(0.0, lo[j]))
        else:
            ell = -max(0.0, min(0.0, hi[j]) - max(P, lo[j]))
        out += ell * D[j]
    return s * out


def test_sampled_tables_reproduce_the_trajectory_at_the_borders():
    """tables.sample_mesh: D3 of the written table equals the trajectory at every border (D2 vertex-major)."""
    from mpeg4fa.authoring.tables import sample_mesh

    unit = 0.03
    borders = (-300, 0, 12, 200, 600)

    def traj(a):           # two vertices on a curved path (model units), amplitude a = P x FAPU
        return np.array([[0.0, -a, 0.3 * max(a, 0) ** 1.5], [0.5 * a, np.sin(a / 5.0), 0.0]])

    idx, D = sample_mesh(traj, np.array([7, 3]), borders, unit)
    assert idx.tolist() == [3, 7]                                   # sorted vertex ids
    assert D.shape == (2 * (len(borders) - 1), 3)
    per = {int(i): D[k * 4:(k + 1) * 4] for k, i in enumerate(idx)}
    for P in borders:
        want = traj(P * unit)
        for row, vid in ((0, 7), (1, 3)):
            np.testing.assert_allclose(_d3(P, borders, per[vid], unit), want[row], atol=2e-4)


def test_fold_free_envelope_on_a_grid():
    """EffectBuilder._envelope: a weight that drops from 1 to 0 across one 1 mm cell, moved 10 mm along the
    drop, folds the sheet; the envelope only raises the weight, keeps frozen vertices, and afterwards no
    triangle turns over (checked by the triangle normals, independently of the solver)."""
    from types import SimpleNamespace

    from mpeg4fa.authoring.builder import UNFOLD_MARGIN, EffectBuilder
    from mpeg4fa.authoring.rig import SkinGeometry

    n = 31
    xs, ys = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    V = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(n * n)])
    q = np.arange(n * n).reshape(n, n)
    a, b, c, d = q[:-1, :-1].ravel(), q[1:, :-1].ravel(), q[1:, 1:].ravel(), q[:-1, 1:].ravel()
    F = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    geo = SimpleNamespace(V=V, F=F, n=len(V))
    geo.edges = SkinGeometry.edges.fget(geo)
    geo.hat_gradients = SkinGeometry.hat_gradients.fget(geo)
    w0 = (V[:, 0] <= 10).astype(float)
    D = np.array([10.0, 0.0, 0.0])
    frozen = V[:, 0] >= 28
    eb = SimpleNamespace(g=geo)

    def flips(w):
        P = V + w[:, None] * D
        n0 = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        n1 = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
        return int(np.count_nonzero(np.einsum("ij,ij->i", n0, n1) < 0))

    assert flips(w0) > 0
    w = EffectBuilder._envelope(eb, w0, [np.broadcast_to(D, V.shape)], frozen)
    assert flips(w) == 0
    assert (w >= w0 - 1e-12).all() and (w <= 1.0).all()
    assert np.array_equal(w[frozen], w0[frozen])
    # the fall-off along the motion is now at least UNFOLD_MARGIN × |D| long (at y = 15, along x)
    row = w[q[:, 15]]
    assert np.count_nonzero((row > 1e-6) & (row < 1 - 1e-6)) >= UNFOLD_MARGIN * 10 - 1


def test_lip_split_stays_fold_free_and_narrow_at_small_values():
    """lipshare._split (the inner/outer share across a lip or corner): 1 on the inner contour and 0 on the
    outer one while the motion is small (s = 1: each lead point moves exactly 1 FAPU per unit); for larger
    displacements |D| its slope across the lip, measured here by finite differences over y = t × height, stays
    below 1/margin per |D|, so the share alone turns no triangle over (1 + D·∇w > 0)."""
    from mpeg4fa.authoring.lipshare import _split

    height, margin = 3.0, 1.3
    t = np.linspace(-0.5, 1.5, 4001)
    narrow = _split(t, 0.5, height, margin)
    assert narrow[np.argmin(np.abs(t))] == pytest.approx(1.0) and narrow[np.argmin(np.abs(t - 1))] == pytest.approx(0.0)
    for dn in (0.5, 2.0, 8.0, 16.0):
        p = _split(t, dn, height, margin)
        assert ((p >= 0) & (p <= 1)).all() and (np.diff(p) <= 1e-12).all()
        slope = np.max(np.abs(np.diff(p) / np.diff(t * height)))
        assert slope * dn <= 1.0 / margin, (dn, slope * dn)


def test_segments_shape_positive_and_negative_values_apart():
    """Recipe ``segments``: a positive ``to`` shapes positive values only, a negative ``to`` negative values only
    (direction = that of positive motion).  Lowered brow (faps.toml, FAP 31): full rate down to -64, then a
    quarter; hand-computed with FAPU 0.05 per unit: at -256: 64 x 0.05 + 192 x 0.05 x 0.25 = 5.6 down."""
    from mpeg4fa.authoring.paths import _path

    r = {"direction": "up", "segments": [{"to": -64, "direction": "up"},
                                          {"to": -256, "direction": "up", "scale": 0.25}]}
    g = _path(r, 31, 0.05)
    np.testing.assert_allclose(g(100 * 0.05), [0, 5.0, 0])          # positive values: linear
    np.testing.assert_allclose(g(-32 * 0.05), [0, -1.6, 0])
    np.testing.assert_allclose(g(-256 * 0.05), [0, -5.6, 0])
    np.testing.assert_allclose(g(-512 * 0.05), [0, -5.6 - 256 * 0.05 * 0.25, 0])    # the last rate goes on
    lip = _path({"direction": "down", "segments": [{"to": 24}, {"to": 600, "scale": 0.5}]}, 4, 0.1)
    np.testing.assert_allclose(lip(-10 * 0.1), [0, 1.0, 0])          # negative values of a positive-only shape
    np.testing.assert_allclose(lip(124 * 0.1), [0, -2.4 - 5.0, 0])
