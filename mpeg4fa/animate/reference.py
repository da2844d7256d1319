"""A straightforward per-vertex, per-FAP reference decoder (plain Python loops), written independently of the
vectorised path (no FaceModel, no compiled tables, 4×4 matrices by Rodrigues' formula instead of
quaternions).  Used by the tests and ``benchmarks/decode.py`` to check the fast decoder; slow by design.

Covers D1 (FAPU), D3 (trajectories), D4 (Transforms), D5 (FAP 1/2), D6 (hold/zero/interpolate), D7 (mirror)
and D9 (Face-frame output).  Scenes must be valid (no error reporting here).
"""

from __future__ import annotations

import math

import numpy as np

from .. import spec


def _fields(node, name, default):
    return node.fields.get(name, default) if node is not None else default


def _rodrigues(axis, angle):
    x, y, z = (float(a) for a in axis)
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    x, y, z = x / n, y / n, z / n
    c, s = math.cos(angle), math.sin(angle)
    C = 1 - c
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]


def _mat3mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _mat4(lin, t):
    return [[lin[0][0], lin[0][1], lin[0][2], t[0]], [lin[1][0], lin[1][1], lin[1][2], t[1]],
            [lin[2][0], lin[2][1], lin[2][2], t[2]], [0.0, 0.0, 0.0, 1.0]]


def _mat4mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def _transpose(m):
    return [list(r) for r in zip(*m)]


def _vrml_matrix(t, r_mat, s, c, so):
    """T·C·R·SR·S·SR⁻¹·C⁻¹ as a 4×4 list matrix."""
    eye = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
    T = _mat4(eye, t)
    C = _mat4(eye, c)
    Ci = _mat4(eye, [-c[0], -c[1], -c[2]])
    R = _mat4(r_mat, [0, 0, 0])
    sr = _rodrigues(so[:3], so[3])
    SR = _mat4(sr, [0, 0, 0])
    SRi = _mat4(_transpose(sr), [0, 0, 0])
    S = _mat4([[s[0], 0, 0], [0, s[1], 0], [0, 0, s[2]]], [0, 0, 0])
    m = T
    for x in (C, R, SR, S, SRi, Ci):
        m = _mat4mul(m, x)
    return m


def ell(p, lo, hi):
    """D3's signed overlap length of [0, P] with [lo, hi] (written as the two cases of DECISIONS.md)."""
    if p >= 0:
        return max(0.0, min(p, hi) - max(0.0, lo))
    return -max(0.0, min(0.0, hi) - max(p, lo))


def _fill_column(trans, vals, frames, policy):
    out = []
    t = len(trans)
    for i in range(t):
        if trans[i]:
            out.append(vals[i])
            continue
        if policy == "zero":
            out.append(0.0)
            continue
        prev = next((j for j in range(i - 1, -1, -1) if trans[j]), None)
        if policy == "hold":
            out.append(vals[prev] if prev is not None else 0.0)
            continue
        nxt = next((j for j in range(i + 1, t) if trans[j]), None)
        if prev is not None and nxt is not None:
            n0, n1 = frames[prev], frames[nxt]
            out.append(vals[prev] + (vals[nxt] - vals[prev]) * (frames[i] - n0) / (n1 - n0))
        elif prev is not None:
            out.append(vals[prev])
        elif nxt is not None:
            out.append(vals[nxt])
        else:
            out.append(0.0)
    return out


def reference_decode(scene, stream, *, unmasked="hold", beyond="extrapolate", table_units="fapu",
                     transform_units="fapu", highlevel_amplitude="raw", mirror=False, fapu=None, frames=None):
    """Per mesh instance (depth-first order), a (T, N, 3) float64 array of Face-frame points.

    ``frames``: optional list of frame indices to decode (values are still filled over the whole stream).
    """
    face = next(n for n in scene.walk() if n.type == "Face")
    fdp = face.fields["fdp"]
    # --- FAPU (D1)
    if fapu is None:
        pts = _fields(fdp.fields.get("featurePointsCoord"), "point", np.zeros((0, 3)))

        def p(label):
            return pts[spec.fdp_index(label)]
        fapu = {"IRISD0": p("3.1")[1] - p("3.3")[1], "ES0": p("3.5")[0] - p("3.6")[0],
                "ENS0": p("3.5")[1] - p("9.15")[1], "MNS0": p("9.15")[1] - p("2.2")[1],
                "MW0": p("8.3")[0] - p("8.4")[0]}
    unit_of = {"IRISD": fapu["IRISD0"] / 1024, "ES": fapu["ES0"] / 1024, "ENS": fapu["ENS0"] / 1024,
               "MNS": fapu["MNS0"] / 1024, "MW": fapu["MW0"] / 1024, "AU": 1e-5, "na": 1.0}
    T = stream.n_frames
    fn = [int(x) for x in stream.frame_numbers]
    # --- D6 fill, per FAP
    low = [[0.0] * 69 for _ in range(T)]
    for f in range(3, 69):
        trans = [bool(stream.mask[i, f - 1]) for i in range(T)]
        vals = [float(stream.values[i, f - 1]) for i in range(T)]
        col = _fill_column(trans, vals, fn, unmasked)
        for i in range(T):
            low[i][f] = col[i]
    hl_policy = "hold" if unmasked == "interpolate" else unmasked
    vis, expr = [], []
    for col, arr, store, k in ((0, stream.viseme, vis, 4), (1, stream.expression, expr, 6)):
        last = [0] * k
        for i in range(T):
            if stream.mask[i, col]:
                last = [int(x) for x in arr[i]]
                store.append(list(last))
            else:
                store.append(list(last) if hl_policy == "hold" else [0] * k)
    # --- D7
    if mirror:
        ever = [False] + [bool(stream.mask[:, f - 1].any()) for f in range(1, 69)]
        avail = list(ever)
        if mirror in (True, "lr"):
            for a, b in spec.LR_PAIRS:
                if ever[a] and not ever[b]:
                    for i in range(T):
                        low[i][b] = low[i][a]
                    avail[b] = True
                elif ever[b] and not ever[a]:
                    for i in range(T):
                        low[i][a] = low[i][b]
                    avail[a] = True
        if mirror in (True, "io"):
            for a, b in spec.IO_PAIRS:
                if avail[a] and not avail[b]:
                    for i in range(T):
                        low[i][b] = low[i][a]
                elif avail[b] and not avail[a]:
                    for i in range(T):
                        low[i][a] = low[i][b]
    # --- scene graph: instances and transforms
    instances = []  # (ifs, [transform nodes outer→inner])

    def walk(node, chain):
        if node is None:
            return
        if node.type == "Transform":
            chain = chain + [node]
        if node.type in ("Transform", "Group", "Anchor", "Billboard", "Collision"):
            for kid in node.fields.get("children", []):
                walk(kid, chain)
        elif node.type == "Shape":
            walk(node.fields.get("geometry"), chain)
        elif node.type == "IndexedFaceSet" and node.fields.get("coord") is not None:
            instances.append((node, chain))

    for root in fdp.fields.get("faceSceneGraph", []):
        walk(root, [])
    tables = list(fdp.fields.get("faceDefTables", []))
    scale_hl = 1.0 / 63 if highlevel_amplitude == "unit" else 1.0
    hi_inf, lo_inf = (math.inf, -math.inf) if beyond == "extrapolate" else (None, None)
    out = [np.zeros((T if frames is None else len(frames),
                     len(inst[0].fields["coord"].fields["point"]), 3)) for inst in instances]
    frame_list = list(range(T)) if frames is None else list(frames)
    for oi, i in enumerate(frame_list):
        # applications: (table, amplitude P, slot) in composition order
        apps = []
        for ti, tab in enumerate(tables):
            f = int(tab.fields.get("fapID", 1))
            sel = int(tab.fields.get("highLevelSelect", 1))
            if f == 1:
                v1, v2, b = vis[i][0], vis[i][1], vis[i][2]
                if v1 == sel and 1 <= sel <= 14:
                    apps.append((1, 0, ti, tab, b * scale_hl))
                if v2 == sel and 1 <= sel <= 14:
                    apps.append((1, 1, ti, tab, (63 - b) * scale_hl))
            elif f == 2:
                e1, i1, e2, i2 = expr[i][0], expr[i][1], expr[i][2], expr[i][3]
                if e1 == sel and 1 <= sel <= 6:
                    apps.append((2, 0, ti, tab, i1 * scale_hl))
                if e2 == sel and 1 <= sel <= 6:
                    apps.append((2, 1, ti, tab, i2 * scale_hl))
            else:
                apps.append((f, 0, ti, tab, low[i][f]))
        apps.sort(key=lambda a: (a[0], a[1], a[2]))
        # local point displacements per Coordinate node
        disp = {}
        tfields = {}
        for f, _slot, _ti, tab, P in apps:
            units = spec.fap(f).units
            s_mesh = 1.0 if (f <= 2 or table_units == "model") else unit_of[units]
            s_tr = 1.0 if (f <= 2 or transform_units == "model") else unit_of[units]
            for fdm in tab.fields.get("faceDefMesh", []):
                target = fdm.fields["faceSceneGraphNode"]
                if target.type == "Shape":  # D18 rule 2: the Shape's IndexedFaceSet
                    target = target.fields["geometry"]
                coord = target.fields["coord"]
                borders = [float(x) for x in fdm.fields["intervalBorders"]]
                idx = [int(x) for x in fdm.fields["coordIndex"]]
                D = fdm.fields["displacements"]
                n_int = len(borders) - 1
                acc = disp.setdefault(id(coord), {})
                for k, v in enumerate(idx):
                    for j in range(n_int):
                        lo, hi = borders[j], borders[j + 1]
                        if j == 0 and lo_inf is not None:
                            lo = lo_inf
                        if j == n_int - 1 and hi_inf is not None:
                            hi = hi_inf
                        length = ell(P, lo, hi)
                        if length == 0.0:
                            continue
                        d = D[k * n_int + j]
                        cur = acc.setdefault(v, [0.0, 0.0, 0.0])
                        for c in range(3):
                            cur[c] += s_mesh * length * float(d[c])
            for fdt in tab.fields.get("faceDefTransform", []):
                node = fdt.fields["faceSceneGraphNode"]
                a = P * s_tr
                st = tfields.setdefault(id(node), {"rot": [], "t": [0.0, 0.0, 0.0], "s": [1.0, 1.0, 1.0]})
                fid = int(fdt.fields.get("fieldId", 1))
                if fid == 1:
                    rd = fdt.fields.get("rotationDef", (0, 0, 1, 0))
                    st["rot"].append(_rodrigues(rd[:3], a * float(rd[3])))
                elif fid == 2:
                    sd = fdt.fields.get("scaleDef", (1, 1, 1))
                    for c in range(3):
                        st["s"][c] *= 1 + a * (float(sd[c]) - 1)
                else:
                    td = fdt.fields.get("translationDef", (0, 0, 0))
                    for c in range(3):
                        st["t"][c] += a * float(td[c])
        for m, (ifs, chain) in enumerate(instances):
            coord = ifs.fields["coord"]
            pts = coord.fields["point"]
            acc = disp.get(id(coord), {})
            mat = [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
            for tr in chain:
                t0 = [float(x) for x in tr.fields.get("translation", (0, 0, 0))]
                r0 = tr.fields.get("rotation", (0, 0, 1, 0))
                s0 = [float(x) for x in tr.fields.get("scale", (1, 1, 1))]
                c0 = [float(x) for x in tr.fields.get("center", (0, 0, 0))]
                so = [float(x) for x in tr.fields.get("scaleOrientation", (0, 0, 1, 0))]
                r_mat = _rodrigues(r0[:3], float(r0[3]))
                st = tfields.get(id(tr))
                if st is not None:
                    for r in st["rot"]:
                        r_mat = _mat3mul(r_mat, r)
                    t0 = [t0[c] + st["t"][c] for c in range(3)]
                    s0 = [s0[c] * st["s"][c] for c in range(3)]
                mat = _mat4mul(mat, _vrml_matrix(t0, r_mat, s0, c0, so))
            for v in range(len(pts)):
                q = [float(pts[v][c]) for c in range(3)]
                if v in acc:
                    q = [q[c] + acc[v][c] for c in range(3)]
                for c in range(3):
                    out[m][oi, v, c] = mat[c][0] * q[0] + mat[c][1] * q[1] + mat[c][2] * q[2] + mat[c][3]
    return out
