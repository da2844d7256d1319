"""Independent reference decoder for the conformance suite.

It reads the case data of :mod:`conformance.model` (not the scene or .fap text) and follows DECISIONS.md
literally, with straight loops over Python floats: D1 (FAPU), D2 (layout, ``displacement_order``), D3 (trajectory,
``beyond``, ``table_units``), D4 (FaceDefTransform, ``transform_units``), D5 (FAP 1/2, ``highlevel_amplitude``),
D6 (``unmasked``), D7 (``mirror``), D9 (output frame, ``face``), D11, D13, D14 (``v20_divisor``), D16, D17.
It shares no code with ``mpeg4fa.model`` or ``mpeg4fa.animate`` and imports nothing from mpeg4fa; numpy is used
only to store the result.  Errors that a case expects are written by hand (``expected_error.toml``); this
module raises plain ``ValueError`` when a positive case's data breaks a rule, so a bad case cannot be generated.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .model import Face, FapNode, Group, Record, Scene, Shape, Stream, Xf

#: FAPU of FAP 1..68, typed from MPEG4-FBA.md §2.1 (checked against faps.csv in the tests).
UNITS: tuple[str, ...] = (
    "na", "na",                                                    # 1, 2
    "MNS", "MNS", "MNS", "MW", "MW", "MNS", "MNS", "MNS", "MNS",    # 3..11
    "MNS", "MNS", "MNS", "MW", "MNS", "MNS", "MNS",                # 12..18
    "IRISD", "IRISD", "IRISD", "IRISD", "AU", "AU", "AU", "AU",    # 19..26
    "ES", "ES", "IRISD", "IRISD",                                  # 27..30
    "ENS", "ENS", "ENS", "ENS", "ENS", "ENS", "ES", "ES",           # 31..38
    "ES", "ES", "ENS", "ENS",                                      # 39..42
    "MW", "MNS", "MW", "MNS", "AU",                                # 43..47
    "AU", "AU", "AU",                                              # 48..50
    "MNS", "MNS", "MW", "MW", "MNS", "MNS", "MNS", "MNS", "MNS", "MNS",  # 51..60
    "ENS", "ENS", "ENS", "ENS", "ENS", "ENS", "ENS", "ENS",        # 61..68
)

#: D7 pairs.
LR_PAIRS = ((6, 7), (8, 9), (10, 11), (12, 13), (19, 20), (21, 22), (23, 24), (25, 26), (27, 28), (29, 30),
            (31, 32), (33, 34), (35, 36), (37, 38), (39, 40), (41, 42), (53, 54), (55, 56), (57, 58), (59, 60),
            (61, 62), (65, 66), (67, 68))
IO_PAIRS = ((4, 51), (5, 52), (6, 53), (7, 54), (8, 55), (9, 56), (10, 57), (11, 58), (12, 59), (13, 60))

#: D12: fdp_index of the FAPU points.
FP_INDEX = {"2.2": 1, "3.1": 14, "3.3": 16, "3.5": 18, "3.6": 19, "8.3": 45, "8.4": 46, "9.15": 67}

DEFAULT_OPTIONS: dict[str, Any] = {
    "fapu": None, "displacement_order": "vertex", "beyond": "extrapolate", "table_units": "fapu",
    "transform_units": "fapu", "highlevel_amplitude": "raw", "unmasked": "hold", "mirror": False,
    "fit": "ignore", "scene_format": "auto", "face": None, "range_check": "default", "v20_divisor": 1,
    "strict_bifs": False,
}


# ----------------------------------------------------------------------------------------------- D1 FAPU

def fapu_raw(points: list | None) -> dict[str, float]:
    """D1: the five raw distances from featurePointsCoord (D12 order).  Raises ValueError when one is not
    computable (missing point) or not positive."""
    pts = points or []

    def p(label: str) -> tuple[float, float, float]:
        i = FP_INDEX[label]
        if i >= len(pts):
            raise ValueError(f"feature point {label} (fdp_index {i}) missing: {len(pts)} points")
        return pts[i]

    raw = {
        "IRISD0": p("3.1")[1] - p("3.3")[1],
        "ES0": p("3.5")[0] - p("3.6")[0],
        "ENS0": p("3.5")[1] - p("9.15")[1],
        "MNS0": p("9.15")[1] - p("2.2")[1],
        "MW0": p("8.3")[0] - p("8.4")[0],
    }
    for k, v in raw.items():
        if not v > 0:
            raise ValueError(f"{k} = {v} is not positive")
    return raw


def unit_of(fap: int, raw: dict[str, float] | None) -> float:
    """FAPU_f (model units per FAP unit, or radians per AU); 1 for FAP 1/2 (D5)."""
    u = UNITS[fap - 1]
    if u == "na":
        return 1.0
    if u == "AU":
        return 1e-5
    if raw is None:
        raise ValueError(f"FAP {fap} needs the {u} FAPU")
    return raw[u + "0"] / 1024.0


# ----------------------------------------------------------------------------------------- D3 trajectory

def overlap_lengths(p: float, borders: list[int], beyond: str) -> list[float]:
    """D3: signed overlap ℓ_j(P) of [0, P] with each interval j of ``borders``."""
    n = len(borders)
    if beyond == "clamp":
        p = min(max(p, borders[0]), borders[-1])
    out = []
    for j in range(n - 1):
        lo = float(borders[j])
        hi = float(borders[j + 1])
        if beyond == "extrapolate":
            if j == 0:
                lo = -math.inf
            if j == n - 2:
                hi = math.inf
        if p >= 0:
            length = max(0.0, min(p, hi) - max(0.0, lo))
        else:
            length = -max(0.0, min(0.0, hi) - max(p, lo))
        out.append(length)
    return out


def check_mesh_entry(entry) -> None:
    """D2 rules (a positive case must satisfy them)."""
    b = entry.borders
    if len(b) < 2 or any(b[i] >= b[i + 1] for i in range(len(b) - 1)) or b.count(0) != 1:
        raise ValueError(f"bad intervalBorders {b}")
    k = len(entry.indices)
    if len(entry.displacements) != k * (len(b) - 1):
        raise ValueError("displacement count")
    if len(set(entry.indices)) != k or any(not 0 <= i < len(entry.mesh.points) for i in entry.indices):
        raise ValueError("bad coordIndex")


def displacement(entry, k: int, j: int, order: str):
    """D2: vector of listed vertex k on interval j."""
    n_int = len(entry.borders) - 1
    if order == "vertex":
        return entry.displacements[k * n_int + j]
    return entry.displacements[j * len(entry.indices) + k]


# ------------------------------------------------------------------------------------------ small maths

def rot_matrix(axis_angle) -> list[list[float]]:
    """3x3 rotation (column vectors) about a normalised axis (Rodrigues)."""
    x, y, z, a = axis_angle
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0:
        if a == 0:
            return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        raise ValueError("zero rotation axis")
    x, y, z = x / n, y / n, z / n
    c, s = math.cos(a), math.sin(a)
    t = 1 - c
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]


def matmul(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    n, m, p = len(a), len(b), len(b[0])
    return [[sum(a[i][k] * b[k][j] for k in range(m)) for j in range(p)] for i in range(n)]


def transpose(a: list[list[float]]) -> list[list[float]]:
    return [list(r) for r in zip(*a)]


def homog(r3: list[list[float]] | None = None, t=(0.0, 0.0, 0.0), s=(1.0, 1.0, 1.0)) -> list[list[float]]:
    """4x4 matrix: rotation r3 (or identity) times diagonal scale s, then translation t."""
    r3 = r3 or [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    m = [[r3[i][j] * s[j] for j in range(3)] + [float(t[i])] for i in range(3)]
    return m + [[0.0, 0.0, 0.0, 1.0]]


def transform_matrix(t, c, r3, so, s) -> list[list[float]]:
    """VRML97: T·C·R·SR·S·SR⁻¹·C⁻¹ (D4, D9)."""
    sr = rot_matrix(so)
    m = homog(t=t)
    for f in (homog(t=c), homog(r3), homog(sr), homog(s=s), homog(transpose(sr)),
              homog(t=(-c[0], -c[1], -c[2]))):
        m = matmul(m, f)
    return m


def apply(m: list[list[float]], p) -> tuple[float, float, float]:
    return tuple(m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3] for i in range(3))  # type: ignore


# ------------------------------------------------------------------------------------ D6, D7, D14, D17

def frames_from_stream(stream: Stream, options: dict) -> list[dict]:
    """Per record: {'frame', 'low': {fap: value} transmitted, 'vis', 'expr'}; D14 v20_divisor applied."""
    div = float(options["v20_divisor"]) if stream.dialect.version == "2.0" else 1.0
    out = []
    for rec in stream.records:
        vis = rec.vis
        out.append({"frame": rec.frame, "low": {f: float(v) / div for f, v in rec.low.items()},
                    "vis": vis, "expr": rec.expr})
    return out


def frames_from_fap_node(node: FapNode) -> list[dict]:
    """D17: one static frame (frame 0); fields written are transmitted."""
    return [{"frame": 0, "low": {f: float(v) for f, v in node.low.items()}, "vis": node.viseme,
             "expr": node.expression}]


def fill_values(frames: list[dict], options: dict) -> tuple[list[list[float]], list, list, set[int]]:
    """D6 then D7.  Returns per-frame values[fap] (index 0..68, 1/2 unused), viseme and expression tuples,
    and the set of low-level FAPs transmitted anywhere."""
    policy = options["unmasked"]
    n = len(frames)
    vals = [[0.0] * 69 for _ in range(n)]
    transmitted = set()
    for fap in range(3, 69):
        tx = [(i, fr["frame"], fr["low"][fap]) for i, fr in enumerate(frames) if fap in fr["low"]]
        if tx:
            transmitted.add(fap)
        for i, fr in enumerate(frames):
            if fap in fr["low"]:
                vals[i][fap] = fr["low"][fap]
                continue
            if policy == "zero" or not tx:
                v = 0.0
            elif policy == "hold":
                before = [t for t in tx if t[0] < i]
                v = before[-1][2] if before else 0.0
            elif policy == "interpolate":
                before = [t for t in tx if t[0] < i]
                after = [t for t in tx if t[0] > i]
                if before and after:
                    (_, n0, v0), (_, n1, v1) = before[-1], after[0]
                    v = v0 + (v1 - v0) * (fr["frame"] - n0) / (n1 - n0)
                elif before:
                    v = before[-1][2]
                else:
                    v = after[0][2]
            else:
                raise ValueError(policy)
            vals[i][fap] = v
    vis, expr = [], []
    for key, width, dest in (("vis", 4, vis), ("expr", 6, expr)):
        last = (0,) * width
        for fr in frames:
            if fr[key] is not None:
                last = tuple(fr[key])
                dest.append(last)
            elif policy == "zero":
                dest.append((0,) * width)
            else:                       # hold, and interpolate acts as hold for FAP 1/2 (D6)
                dest.append(last)
    mirror = options["mirror"]
    available = set(transmitted)
    if mirror in (True, "lr"):
        for a, b in LR_PAIRS:
            for src, dst in ((a, b), (b, a)):
                if src in transmitted and dst not in transmitted:
                    for row in vals:
                        row[dst] = row[src]
                    available.add(dst)
    if mirror in (True, "io"):
        pool = available if mirror is True else transmitted
        for a, b in IO_PAIRS:
            for src, dst in ((a, b), (b, a)):
                if src in pool and dst not in pool:
                    for row in vals:
                        row[dst] = row[src]
    return vals, vis, expr, transmitted


# ------------------------------------------------------------------------------------------ scene walk

def walk_instances(children, chain: list[Xf], out: list) -> None:
    """D9: IndexedFaceSet instances in depth-first document order with their Transform chain."""
    for c in children:
        if isinstance(c, Shape):
            out.append((c.mesh, list(chain)))
        elif isinstance(c, Xf):
            walk_instances(c.children, chain + [c], out)
        elif isinstance(c, Group):
            walk_instances(c.children, chain, out)


def fan(faces: list[list[int]]) -> list[tuple[int, int, int]]:
    """Fan triangulation: polygon (a, b, c, d) -> (a, b, c), (a, c, d)."""
    tris = []
    for poly in faces:
        for i in range(1, len(poly) - 1):
            tris.append((poly[0], poly[i], poly[i + 1]))
    return tris


def pick_face(scene: Scene, options: dict) -> Face:
    """D9 option ``face``: first Face, or the one with that DEF name."""
    if options["face"] is None:
        return scene.faces[0]
    for f in scene.faces:
        if f.def_name == options["face"]:
            return f
    raise ValueError(f"no Face named {options['face']}")


# ------------------------------------------------------------------------------------------ the decoder

def amplitudes(table, vals_row, vis, expr, options) -> list[float]:
    """D5 / D3: the amplitudes P with which ``table`` applies in one frame (empty: not applied)."""
    if table.fap >= 3:
        return [vals_row[table.fap]]
    select = 1 if table.select is None else table.select
    out = []
    if table.fap == 1:
        v1, v2, b, _def = vis
        if v1 != 0 and v1 == select:
            out.append(float(b))
        if v2 != 0 and v2 == select:
            out.append(float(63 - b))
    else:
        e1, i1, e2, i2, _init, _def = expr
        if e1 != 0 and e1 == select:
            out.append(float(i1))
        if e2 != 0 and e2 == select:
            out.append(float(i2))
    if options["highlevel_amplitude"] == "unit":
        out = [p / 63.0 for p in out]
    return out


def decode(scene: Scene, stream: Stream | None, options: dict | None = None,
           dtype: type = np.float32) -> dict[str, np.ndarray]:
    """Expected output arrays in the NPZ layout (frame, time, mesh_names, points_kkk (T, N, 3) ``dtype``,
    faces_kkk (F, 3) int32)."""
    opts = dict(DEFAULT_OPTIONS)
    opts.update(options or {})
    face = pick_face(scene, opts)
    for t in face.tables:
        for e in t.meshes:
            check_mesh_entry(e)
    if stream is not None:
        frames = frames_from_stream(stream, opts)
        fps = float(stream.fps)
    elif face.fap_node is not None:
        frames = frames_from_fap_node(face.fap_node)
        fps = 1.0
    else:
        raise ValueError("a case needs a stream or a FAP node")
    vals, vis, expr, _tx = fill_values(frames, opts)

    # D1: needed only when some length-FAPU table is read in FAPU units.
    raw = None
    if opts["fapu"] is not None:
        raw = {k: float(v) for k, v in opts["fapu"].items()}
    else:
        need = False
        for t in face.tables:
            if t.fap >= 3 and UNITS[t.fap - 1] not in ("AU", "na"):
                if (t.meshes and opts["table_units"] == "fapu") or (t.xforms and opts["transform_units"] == "fapu"):
                    need = True
        if need:
            raw = fapu_raw(face.feature_points)

    instances: list = []
    walk_instances(face.graph, [], instances)
    meshes = []
    for m, _chain in instances:
        if all(m is not x for x in meshes):
            meshes.append(m)
    xforms: list[Xf] = []
    for _m, chain in instances:
        for x in chain:
            if all(x is not y for y in xforms):
                xforms.append(x)

    # Transform entries in composition order: fapID order, then document order (D4, D5, D13).
    xf_entries = []
    order = 0
    for t in face.tables:
        for e in t.xforms:
            xf_entries.append((t.fap, order, t, e))
            order += 1
    xf_entries.sort(key=lambda x: (x[0], x[1]))

    n_frames = len(frames)
    out_points: list[list] = [[] for _ in instances]
    for i in range(n_frames):
        # D3: local displacements.
        local = {id(m): [list(p) for p in m.points] for m in meshes}
        for t in face.tables:
            for p in amplitudes(t, vals[i], vis[i], expr[i], opts):
                if t.fap <= 2 or opts["table_units"] == "model":
                    s = 1.0
                else:
                    s = unit_of(t.fap, raw)
                for e in t.meshes:
                    ell = overlap_lengths(p, e.borders, opts["beyond"])
                    pts = local.get(id(e.mesh))
                    if pts is None:       # a FaceDefMesh on a mesh that is not instantiated
                        continue
                    for k, vi in enumerate(e.indices):
                        for j, length in enumerate(ell):
                            d = displacement(e, k, j, opts["displacement_order"])
                            for c in range(3):
                                pts[vi][c] += s * length * d[c]
        # D4: Transform fields.
        state = {}
        for x in xforms:
            state[id(x)] = {"r": rot_matrix(x.rotation), "t": list(x.translation), "s": list(x.scale)}
        for fap, _o, t, e in xf_entries:
            st = state.get(id(e.xf))
            if st is None:
                continue
            for p in amplitudes(t, vals[i], vis[i], expr[i], opts):
                if fap <= 2:
                    a = p
                elif opts["transform_units"] == "model":
                    a = p
                else:
                    a = p * unit_of(fap, raw)
                fid = 1 if e.field_id is None else e.field_id
                if fid == 1:
                    rd = e.rotation_def or (0.0, 0.0, 1.0, 0.0)
                    st["r"] = matmul(st["r"], rot_matrix((rd[0], rd[1], rd[2], a * rd[3])))
                elif fid == 2:
                    sd = e.scale_def or (1.0, 1.0, 1.0)
                    st["s"] = [st["s"][c] * (1 + a * (sd[c] - 1)) for c in range(3)]
                elif fid == 3:
                    td = e.translation_def or (0.0, 0.0, 0.0)
                    st["t"] = [st["t"][c] + a * td[c] for c in range(3)]
                else:
                    raise ValueError(f"fieldId {fid}")
        # D9: Face-frame points.
        for n, (m, chain) in enumerate(instances):
            mats = []
            for x in chain:
                st = state[id(x)]
                mats.append(transform_matrix(st["t"], x.center, st["r"], x.scale_orientation, st["s"]))
            pts = []
            for p in local[id(m)]:
                q = tuple(p)
                for mat in reversed(mats):      # innermost first, outermost last
                    q = apply(mat, q)
                pts.append(q)
            out_points[n].append(pts)

    result: dict[str, np.ndarray] = {
        "frame": np.array([fr["frame"] for fr in frames], dtype=np.int64),
        "time": np.array([fr["frame"] / fps for fr in frames], dtype=np.float64),
        "mesh_names": np.array([m.name for m, _c in instances], dtype=str),
    }
    for n, (m, _c) in enumerate(instances):
        result[f"points_{n:03d}"] = np.array(out_points[n], dtype=dtype).reshape(n_frames, len(m.points), 3)
        result[f"faces_{n:03d}"] = np.array(fan(m.faces), dtype=np.int32).reshape(-1, 3)
    return result


def decode_raw(scene: Scene, stream: Stream | None, options: dict | None = None) -> list[list]:
    """Like :func:`decode` but float64 points of instance 0 per frame (for the worked-example tests)."""
    return decode(scene, stream, options, dtype=np.float64)["points_000"].tolist()


__all__ = ["decode", "fapu_raw", "unit_of", "overlap_lengths", "transform_matrix", "rot_matrix", "fill_values",
           "UNITS", "LR_PAIRS", "IO_PAIRS", "Record"]
