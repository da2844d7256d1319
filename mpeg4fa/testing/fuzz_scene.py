"""Mutation fuzzing of the scene reader (used by tests/test_scene_fuzz.py and benchmarks/fuzz_scene.py).

:func:`mutate` applies a few random edits (delete, duplicate, insert a grammar token, swap numbers for
non-finite or huge ones...) to a seed text; :func:`fuzz_once` parses the result and returns the exception if it
is not an :class:`~mpeg4fa.errors.Mpeg4faError` (a crash), else None.
"""

from __future__ import annotations

import random
import re
from typing import Any

from ..errors import Mpeg4faError
from ..scene.parser import Limits
from ..scene.reader import parse

TOKENS = ["[", "]", "{", "}", '"', "#", ",", "DEF", "USE", "NULL", "PROTO", "EXTERNPROTO", "IS", "ROUTE", "TO",
          "field", "eventIn", "SFNode", "MFInt32", "nan", "-inf", "1e999", "0x7fffffff", "99999999999",
          "-", ".", "1.2.3", "TRUE", "Group", "Transform", "Face", "FDP", "FAP", "FIT", "FaceDefTables",
          "FaceDefMesh", "FaceDefTransform", "Viseme", "Expression", "Script", "children", "point", "fapID",
          "AT", "InitialObjectDescriptor", "\\", "\n", "\r", "\ufeff", "\x00", "é", "DEF A", "USE A",
          "#VRML V1.0 ascii\n", "coordIndex", "displacements", "image", "2 2 1", "\t", "1" * 5000,
          "0x" + "f" * 5000, "9" * 400 + ".5", "a" * 3000]

SEEDS = [
    "#VRML V2.0 utf8\nDEF A Shape { geometry Box { size 1 2 3 } } Group { children [ USE A, USE A ] }\n",
    "#VRML V2.0 utf8\nFace { fap FAP { open_jaw 5 viseme Viseme { viseme_select1 2 } } fdp FDP {\n"
    " featurePointsCoord Coordinate { point [ 0 0 0, 1 1 1 ] }\n"
    " faceDefTables [ FaceDefTables { fapID 3 faceDefMesh [ FaceDefMesh { faceSceneGraphNode DEF J\n"
    "  IndexedFaceSet { coord Coordinate { point [ 0 0 0 1 0 0 0 1 0 ] } coordIndex [ 0 1 2 -1 ] }\n"
    "  intervalBorders [ -10 0 10 ] coordIndex [ 0 ] displacements [ 0 1 0, 0 2 0 ] } ]\n"
    "  faceDefTransform [ FaceDefTransform { faceSceneGraphNode DEF T Transform { } fieldId 3 } ] } ]\n"
    " faceSceneGraph [ USE T Shape { geometry USE J } ] }\n fit FIT { FAPs [ 3 -1 ] Graph [ 3 ] } }\n",
    "#VRML V2.0 utf8\nPROTO P [ field SFVec3f a 1 1 1 eventIn MFNode go ]\n"
    "{ Transform { scale IS a addChildren IS go } }\n"
    "EXTERNPROTO E [ field SFInt32 n ] \"e.wrl\"\nDEF X P { a 2 2 2 } E { n 3 }\n"
    "DEF S Script { eventIn SFBool go field SFInt32 k 3 url \"js:\" }\n"
    "DEF TS TimeSensor { } ROUTE TS.isActive TO S.go\n",
    "InitialObjectDescriptor { objectDescriptorID 1 }\nOrderedGroup { children [ WorldInfo { title \"t\" "
    "info [ \"a\" \"b\" ] } PixelTexture { image 2 1 1 0 255 } ] }\nAT 0 { REPLACE X.y BY 3 }\n",
]

def every_node_text(seed: int = 0) -> str:
    """VRML text of a scene holding one node of every type in the node-spec table with every writable field
    set (small random values; node fields get a shared node of the right kind), for fuzz seeds."""
    import numpy as np

    from ..scene import nodespec
    from ..scene.ndt import sample_type
    from ..scene.nodes import Node, Scene, SFImage
    from ..scene.writer import write

    rng = np.random.default_rng(seed)
    leaf = Node("Group", def_name="Leaf")
    roots = []
    for ntype, iface in nodespec.NODE_SPECS.items():
        node = Node(ntype)
        for spec in iface.values():
            if not spec.has_value:
                continue
            t = spec.type
            value: Any
            if t in ("SFNode", "MFNode"):
                want = sample_type(ntype, spec.name)  # a node of the field's NDT (D18)
                child = leaf if want == "Group" else Node(want)
                value = child if t == "SFNode" else [child]
            elif t == "SFBool":
                value = bool(rng.integers(2))
            elif t in ("SFInt32", "MFInt32"):
                lo, hi = spec.bounds or (-5, 100)
                value = int(rng.integers(lo, hi + 1)) if t == "SFInt32" else rng.integers(lo, hi + 1, 4)
            elif t == "SFString":
                value = "s"
            elif t == "MFString":
                value = ["a", "b"]
            elif t == "SFImage":
                value = SFImage(1, 2, 1, np.array([3, 200]))
            else:
                n = nodespec.ARITY[t]
                k = n if t.startswith("SF") else 2 * n
                value = np.round(rng.normal(0, 2, k), 3)
                if t in ("SFFloat", "SFTime"):
                    value = float(value[0])
                elif t.startswith("MF") and n > 1:
                    value = value.reshape(-1, n)
            node.fields[spec.name] = value
        roots.append(node)
    return write(Scene(roots), bifs=False)


def seeds() -> list[str]:
    """The fuzz seeds: :data:`SEEDS` plus :func:`every_node_text`."""
    return SEEDS + [every_node_text()]


#: small limits so mutated instancing/nesting blowups fail fast
FUZZ_LIMITS = Limits(max_depth=64, max_nodes=10_000, max_expanded_nodes=100_000, max_bytes=1 << 20)


NUMBERS = ["-1", "0", "1", "-0", "0.5", "1e308", "1e309", "2147483647", "2147483648", "-2147483649", "69", "68",
           "15", "14", "11", "64", "1024", "7", "-2", "3.0", "0x10", "1e-400"]
_NUM_RE = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?![\w.])")


def mutate(text: str, rng: random.Random, n_edits: int | None = None) -> str:
    """A few random edits of ``text`` (character, token, slice and number edits)."""
    s = text
    for _ in range(n_edits if n_edits is not None else rng.randint(1, 4)):
        if not s:
            s = rng.choice(TOKENS)
            continue
        i = rng.randrange(len(s))
        op = rng.randrange(8)
        if op >= 6:  # replace a number near i by a boundary value (keeps the text mostly valid)
            m = _NUM_RE.search(s, i) or _NUM_RE.search(s)
            if m:
                s = s[:m.start()] + rng.choice(NUMBERS) + s[m.end():]
        elif op == 0:
            s = s[:i] + s[i + rng.randint(1, 8):]
        elif op == 1:
            s = s[:i] + " " + rng.choice(TOKENS) + " " + s[i:]
        elif op == 2:
            j = min(len(s), i + rng.randint(1, 40))
            s = s[:j] + s[i:j] + s[j:]
        elif op == 3:
            s = s[:i] + chr(rng.randrange(0x20, 0x7f)) + s[i + 1:]
        elif op == 4:
            s = s[:i] + rng.choice(TOKENS)
        else:
            j = min(len(s), i + rng.randint(1, 200))
            s = s[:i] + s[i:j] * rng.randint(2, 6) + s[j:]
    return s


def fuzz_once(text: str) -> BaseException | None:
    """Parse ``text`` (and write + re-parse it when it parses); a non-Mpeg4faError exception is returned."""
    try:
        scene = parse(text, "fuzz.wrl", limits=FUZZ_LIMITS)
    except Mpeg4faError:
        return None
    except Exception as exc:  # a crash: what the fuzzer looks for
        return exc
    try:
        from ..scene.graph import scenes_equal
        from ..scene.writer import write

        again = parse(write(scene, scene.format, bifs=False), "rt.wrl", format=scene.format,
                      limits=Limits(max_depth=64, max_nodes=10_000, max_expanded_nodes=100_000,
                                    max_bytes=1 << 24))
        if not scenes_equal(scene, again, names=False):
            return AssertionError("round trip changed the scene")
    except Mpeg4faError as exc:
        return AssertionError(f"written scene does not parse back: {exc}")
    except Exception as exc:
        return exc
    return None
