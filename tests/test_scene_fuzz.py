"""Property and fuzz tests of the scene reader/writer: hypothesis-generated scenes (every face node included)
round-trip through write/parse; mutated and random texts raise only Mpeg4faError."""

from __future__ import annotations

import random
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mpeg4fa.errors import Mpeg4faError
from mpeg4fa.scene import Node, Scene, ndt, nodespec, parse, scenes_equal, to_bifs, write
from mpeg4fa.testing.fuzz_scene import FUZZ_LIMITS, fuzz_once, mutate, seeds

SEEDS = seeds()
from mpeg4fa.scene.lexer import Lexer, _fast_convert
from mpeg4fa.scene.nodes import SFImage

FACE = list(nodespec.FACE_NODES)
OTHER = ["Transform", "Group", "Shape", "IndexedFaceSet", "Coordinate", "TextureCoordinate", "Material",
         "Appearance", "PixelTexture", "WorldInfo", "NavigationInfo", "Viewpoint", "Switch", "LOD",
         "OrientationInterpolator", "TimeSensor", "Background", "Extrusion", "OrderedGroup", "Billboard"]
TYPES = FACE + OTHER

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
int32 = st.integers(-(2 ** 31), 2 ** 31 - 1)
text_st = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\r"), max_size=12)


def _plain(draw, spec: nodespec.FieldSpec):
    t = spec.type
    if t == "SFBool":
        return draw(st.booleans())
    if t == "SFInt32":
        lo, hi = spec.bounds or (-(2 ** 31), 2 ** 31 - 1)
        return draw(st.integers(lo, hi))
    if t in ("SFFloat", "SFTime"):
        return draw(finite)
    if t == "SFString":
        return draw(text_st)
    if t == "MFString":
        return draw(st.lists(text_st, max_size=3))
    if t == "SFImage":
        w, h = draw(st.integers(0, 3)), draw(st.integers(0, 2))
        c = draw(st.integers(1, 4))
        return SFImage(w, h, c, np.array(draw(st.lists(st.integers(0, 2 ** 24), min_size=w * h, max_size=w * h)),
                                         dtype=np.int64))
    n = nodespec.ARITY[t]
    if t == "MFInt32":
        lo, hi = spec.bounds or (-(2 ** 31), 2 ** 31 - 1)
        return np.array(draw(st.lists(st.integers(lo, hi), max_size=6)), dtype=np.int64)
    if t.startswith("SF"):
        return np.array(draw(st.lists(finite, min_size=n, max_size=n)), dtype=np.float64)
    k = draw(st.integers(0, 4))
    arr = np.array(draw(st.lists(finite, min_size=k * n, max_size=k * n)), dtype=np.float64)
    return arr if n == 1 else arr.reshape(k, n)


@st.composite
def scenes(draw):
    """A random DAG of nodes (later nodes use earlier ones, so sharing without cycles); face NDTs respected."""
    pool: list[Node] = []
    n_nodes = draw(st.integers(1, 14))
    names = iter(f"N{i}" for i in range(1000))
    for _ in range(n_nodes):
        ntype = draw(st.sampled_from(TYPES))
        iface = nodespec.NODE_SPECS[ntype]
        writable = [f for f in iface.values() if f.has_value]
        chosen = draw(st.lists(st.sampled_from(writable), unique_by=lambda f: f.name, max_size=5)) if writable else []
        node = Node(ntype)
        for spec in chosen:
            if spec.type in ("SFNode", "MFNode"):  # node data types respected (D18)
                cands = [p for p in pool if ndt.check(ntype, spec.name, p.type) is None]
                if spec.type == "SFNode":
                    node.fields[spec.name] = draw(st.sampled_from(cands)) if cands and draw(st.booleans()) else None
                else:
                    node.fields[spec.name] = draw(st.lists(st.sampled_from(cands), max_size=3)) if cands else []
            else:
                node.fields[spec.name] = _plain(draw, spec)
        if draw(st.booleans()):
            node.def_name = next(names)
        pool.append(node)
    # roots: the last few nodes (the others are reachable or dropped)
    k = draw(st.integers(1, min(3, len(pool))))
    return Scene(pool[-k:])


def _shared(scene: Scene) -> bool:
    seen, again = set(), False
    for n in scene.walk():
        again |= id(n) in seen
        seen.add(id(n))
    return again


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes(), st.sampled_from(["vrml", "bt"]))
def test_write_parse_round_trip(scene, fmt):
    text = write(scene, fmt, bifs=False)
    back = parse(text, format=fmt)
    assert scenes_equal(scene, back, names=False)
    # parse(write(parse(x))) == parse(x), and the text is a fixed point
    again = parse(write(back, fmt, bifs=False), format=fmt)
    assert scenes_equal(back, again)
    assert write(again, fmt, bifs=False) == write(back, fmt, bifs=False)
    # the BIFS-typed form (D18): reads back as to_bifs(scene), is a fixed point and has no NDT warning
    typed = parse(write(scene, fmt), format=fmt)
    assert scenes_equal(to_bifs(scene, fmt), typed, names=False)
    assert write(typed, fmt) == write(to_bifs(scene, fmt), fmt)


def _value_rng(rng: np.random.Generator, spec: nodespec.FieldSpec):
    """A random valid value of a non-node field (awkward floats: tiny, huge, negative zero)."""
    t = spec.type
    if t == "SFBool":
        return bool(rng.integers(2))
    if t == "SFInt32":
        lo, hi = spec.bounds or (-(2 ** 31), 2 ** 31 - 1)
        return int(rng.integers(lo, hi, endpoint=True))
    floats = lambda k: np.concatenate([rng.normal(0, 1e3, k - 2), [-0.0, 1e-310]])[rng.permutation(k)]
    if t in ("SFFloat", "SFTime"):
        return float(floats(3)[0])
    if t == "SFString":
        return 'a "b" \\ ü'
    if t == "MFString":
        return ["x", "", "y z"]
    if t == "SFImage":
        return SFImage(2, 2, 3, rng.integers(0, 2 ** 24, 4))
    n = nodespec.ARITY[t]
    if t == "MFInt32":
        lo, hi = spec.bounds or (-(2 ** 31), 2 ** 31 - 1)
        return rng.integers(lo, hi, 7, endpoint=True)
    if t.startswith("SF"):
        return floats(max(n, 3))[:n]
    arr = floats(5 * n)
    return arr if n == 1 else arr.reshape(5, n)


@pytest.mark.parametrize("ntype", sorted(nodespec.NODE_SPECS))
def test_every_field_of_every_node_round_trips(ntype):
    """Each node type with all its writable fields set (node fields get a node of the right NDT, shared)."""
    rng = np.random.default_rng(zlib.crc32(ntype.encode()))
    node = Node(ntype, def_name="Top")
    leaf = Node("Group")
    for spec in nodespec.NODE_SPECS[ntype].values():
        if not spec.has_value:
            continue
        if spec.type in ("SFNode", "MFNode"):
            want = ndt.sample_type(ntype, spec.name)
            child = leaf if want == "Group" else Node(want)
            node.fields[spec.name] = child if spec.type == "SFNode" else [child, child]
        else:
            node.fields[spec.name] = _value_rng(rng, spec)
    scene = Scene([node])
    for fmt in ("vrml", "bt"):
        back = parse(write(scene, fmt, bifs=False), format=fmt)
        assert scenes_equal(scene, back, names=False)
        assert set(back.roots[0].fields) == set(node.fields)
        # the BIFS-typed form (D18 rule 3) reads back as to_bifs of the scene, with no node-type finding
        typed = parse(write(scene, fmt), format=fmt)
        assert scenes_equal(to_bifs(scene, fmt), typed, names=False)
        if fmt == "vrml" or "SF3DNode" in ndt.ndts_of(ntype):  # (in BT the top node sits in an OrderedGroup)
            assert not [d for d in typed.diagnostics if d.code == "BIF001"]


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=200))
def test_random_text_only_mpeg4fa_errors(text):
    try:
        parse(text, limits=FUZZ_LIMITS)
    except Mpeg4faError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(["0", "1", "-2", "3.5", ".5", "5.", "+1", "1e5", "1e-5", "1E+3", "e5", "1.2.3",
                                 "nan", "inf", "-", "+", "0x1F", "1e", "--1", "x", ",", " ", "\n", "1_0", "١"]),
                max_size=12), st.booleans())
def test_bulk_fast_path_agrees_with_slow_path(tokens, is_int):
    body = " ".join(tokens)
    fast = _fast_convert(body, is_int)
    lx = Lexer("[" + body + "]", "t")
    try:
        slow = lx._slow_numbers(is_int, "f", 0)
    except Mpeg4faError:
        slow = None
    if fast is not None:
        assert slow is not None and np.array_equal(fast, slow) and fast.dtype == slow.dtype


def test_mutation_fuzz_short():
    rng = random.Random(20261213)
    crashes = []
    for i in range(3000):
        text = mutate(SEEDS[i % len(SEEDS)], rng)
        exc = fuzz_once(text)
        if exc is not None:
            crashes.append((text, exc))
    assert not crashes, crashes[:3]


@pytest.mark.parametrize("seed", SEEDS)
def test_fuzz_seeds_are_valid(seed):
    assert fuzz_once(seed) is None
    parse(seed)
