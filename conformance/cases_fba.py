"""D15 cases: binary FBA bitstreams (MPEG4-FBA.md §7).  Each ``stream.fba`` is written by ``fba_bits.py`` (an
independent bit-by-bit writer) from quantiser levels; the decoded values are stated here by hand
(level × QP × fap_quant, D15 worked example) and decoded to meshes by the reference decoder."""

from __future__ import annotations

from .build import MNS, Case, ErrCase, one_face, shapes, stream
from .cases_core import line_table
from .reference import UNITS
from .fba_bits import Writer, qp
from .model import Mesh, MeshEntry, Record, Table

CASES: list[Case | ErrCase] = []
FPS_2997 = (29 + 15 / 16) * 1000 / 1001          # D15 worked example: 29.907592407592…


def model():
    m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(6)], [[0, 1, 2, 3], [1, 4, 2], [2, 4, 5]])
    return one_face([line_table(3, m, 0, (0, -0.001, 0), borders=(-8000, 0, 8000)),
                     line_table(4, m, 1, (0, -0.002, 0.001), borders=(-8000, 0, 8000)),
                     line_table(5, m, 2, (0, 0.001, 0), borders=(-8000, 0, 8000)),
                     line_table(19, m, 3, (0, -0.01, 0)),
                     Table(1, 4, meshes=[MeshEntry(m, [0, 63], [4], [(0, 0, 0.01)])]),
                     Table(2, 5, meshes=[MeshEntry(m, [0, 63], [5], [(0.01, 0, 0)])])], shapes(m))


def pos(c: Case) -> Case:
    CASES.append(c)
    return c


def neg(name: str, title: str, data: bytes, error: str, offset: int | None, contains: str, **kw) -> None:
    CASES.append(ErrCase(name, "D15", title, model(), data, error, "stream.fba", None, contains=contains,
                         byte_offset=offset, covers=["D15", "fba:refusal"] + kw.pop("covers", []), **kw))


# ------------------------------------------------------------------------------------------- positive
w = Writer()
w.intra(4, {3: 30}, rate=(29, 15, 1))                 # q 30 -> 30·QP 4·fap_quant 4 = 480 MNS
w.inter({3: 1}, skip=3)                               # +1·16 at frame 0 + 1 + 3
pos(Case("fba_d15_worked_example", "D15", "D15 example: 29 + 15/16 fps × 1000/1001, FAP 3 q = 30 at fap_quant 4 "
         "-> 480 MNS, an inter plane +16 after 3 skipped frames", model(),
         stream(FPS_2997, [(0, {3: 480}), (4, {3: 496})]), fba=w.end(),
         covers=["D15", "fba:frame_rate_1000_1001", "fba:skip", "fba:inter"],
         hand=[(0, 0, 0, (0.0, -480 * MNS * 0.001, 0.0)), (0, 1, 0, (0.0, -496 * MNS * 0.001, 0.0))]))

w = Writer()
w.intra(2, {3: 10, 4: -5}, rate=(30, 0, 1))
for k in range(1, 4):
    w.inter({3: k, 4: -1})
vals, v3, v4 = [], 10, -5
for k in range(4):
    if k:
        v3, v4 = v3 + k, v4 - 1
    vals.append((k, {3: v3 * qp(3) * 2, 4: v4 * qp(4) * 2}))
pos(Case("fba_frame_rate_30000_1001", "D15", "frame_rate 30, frequency_offset 1: 30 × 1000/1001 fps", model(),
         stream(30 * 1000 / 1001, vals), fba=w.end(), covers=["D15", "fba:frame_rate_1000_1001", "fba:inter"]))

w = Writer()
w.intra(1, {3: 5}, rate=None)                         # no frame rate sent: 30 fps (D15.7)
w.inter({3: 0})
w.inter({3: 2}, skip=2)
w.inter({3: -1})
pos(Case("fba_skipped_frames", "D15", "skips 0, 0, 2, 0 at the default 30 fps: frames 0 1 4 5, times 0 1/30 4/30 5/30",
         model(), stream(30, [(0, {3: 20}), (1, {3: 20}), (4, {3: 28}), (5, {3: 24})]), fba=w.end(),
         covers=["D15", "fba:skip", "fba:default_rate"]))

w = Writer()
w.intra(1, {3: 1750, 4: -1500}, new_max={3: 30, 4: 10}, new_min={3: 18, 4: 25})   # ±1800 / -1500 symbols
w.inter({3: 10, 4: 0})
pos(Case("fba_new_min_max", "D15", "new intra bounds (m = 30 -> 1800, m = 25 -> -1500): FAP 3 = 7000 MNS, FAP 4 = "
         "-3000 MNS beyond the default alphabets", model(),
         stream(25, [(0, {3: 7000, 4: -3000}), (1, {3: 7040, 4: -3000})]), fba=w.end(),
         options={"range_check": "lenient"}, covers=["D15", "fba:new_min_max", "opt:range_check"]))

for mode in ("per_intra", "once"):
    w = Writer()
    w.intra(4, {3: 30})
    w.intra(8, {3: 30}, alphabet={3: 270} if mode == "once" else None)   # "once": ±270 stays in force
    pos(Case(f"fba_alphabet_{mode}", "D15", f"a second intra plane with fap_quant 8 and no new bounds: alphabet "
             f"{'±135' if mode == 'per_intra' else '±270 (VIS-DEC)'}; q = 30 -> 960 MNS", model(),
             stream(25, [(0, {3: 480}), (1, {3: 960})]), fba=w.end(),
             options={} if mode == "per_intra" else {"alphabet_defaults": "once"},
             covers=["D15", "opt:alphabet_defaults"]))

w = Writer()
w.intra(0, {3: 1080, 5: 1860})       # 23 zeros in the segment: a 1 stuffed within its last 14 bits (D15.9)
STUFFED = w.raw()
assert "0" * 22 + "1" + "0" in STUFFED[-26:]
pos(Case("fba_stuffing_last_14_bits", "D15", "D15.9: a stuffed 1 after 22 zero bits within the last 14 bits of a "
         "segment (fap_quant 0: FAP 3 = 1080, FAP 5 = 1860)", model(),
         stream(25, [(0, {3: 1080, 5: 1860})]), fba=w.end(), covers=["D15", "fba:emulation_prevention"]))

w = Writer()
w.intra(0, {3: 1080, 5: 1860})
w.inter({3: 0, 5: 0})
w.plane_start()
w.intra(0, {3: 1080, 5: 1860})
pos(Case("fba_stuffing_then_start_code", "D15", "D15.9: segments with stuffed bits followed by further planes and "
         "a plane start code", model(),
         stream(25, [(0, {3: 1080, 5: 1860}), (1, {3: 1080, 5: 1860}), (2, {3: 1080, 5: 1860})]), fba=w.end(),
         covers=["D15", "fba:emulation_prevention", "fba:plane_start_code"]))

w = Writer(start=0x00000101)
w.intra(1, {3: 40})
w.plane_start(0x00000103)
w.inter({3: -2})
LEGACY = w.end()
pos(Case("fba_legacy_start_codes", "D15", "legacy start codes 0x101 and 0x103 are accepted (warning)", model(),
         stream(25, [(0, {3: 160}), (1, {3: 152})]), fba=LEGACY, covers=["D15", "opt:legacy_start_codes"]))

w = Writer()
w.intra(2, {3: 6}, vis=(4, 9, 20, 1), expr=(5, 30, 2, 10, 1, 0))
w.inter({3: -1}, vis=(0, -9, 1, 0), expr=(0, 1, -2, -5, 0, 1))
pos(Case("fba_fap1_fap2", "D15", "FAP 1 and FAP 2 segments: selects, blend/intensities with step fap_quant, flags",
         model(), stream(25, [Record(0, {3: 6 * 8}, (4, 9, 40, 1), (5, 60, 2, 20, 1, 0)),
                              Record(1, {3: 5 * 8}, (4, 0, 42, 0), (5, 62, 0, 10, 0, 1))]), fba=w.end(),
         covers=["D15", "fap1", "fap2", "D5", "D16", "group:1"]))

# every FAP group's mask, with mask types 1, 2 and 3 (1 and 2 read alike, D15.5)
mesh = Mesh("All", [(float(i), 0.0, 0.0) for i in range(66)], [[i, i + 1, i + 2] for i in range(64)])
tables = [line_table(f, mesh, f - 3, (0.0, 0.001 * (1000 if UNITS[f - 1] == "AU" else 1), 0.0),
                     borders=(-400000000, 0, 400000000)) for f in range(3, 69)]
levels = {f: ((f * 7) % 19) - 9 for f in range(3, 69)}
levels = {f: (abs(v) if f in (3, 14, 41, 42, 47) else v) for f, v in levels.items()}
types = {1: 3, 2: 1, 3: 2, 4: 3, 5: 1, 6: 3, 7: 2, 8: 3, 9: 1}
w = Writer()
w.intra(1, levels, types=types)
diffs = {f: (f % 3) - 1 for f in levels}
w.inter(diffs)
recs = [(0, {f: levels[f] * qp(f) for f in levels}), (1, {f: (levels[f] + diffs[f]) * qp(f) for f in levels})]
pos(Case("fba_group_masks", "D15", "all ten FAP groups' masks (types 1, 2, 3) in one intra plane and an inter plane",
         one_face(tables, shapes(mesh)), stream(25, recs), fba=w.end(), options={"range_check": "lenient"},
         covers=["D15", "fba:mask_types"] + [f"group:{g}" for g in range(2, 11)]))

# ------------------------------------------------------------------------------------------- negative
def _plain(**kw) -> Writer:
    w = Writer()
    w.intra(4, {3: 30}, **kw)
    return w


w = _plain(coding_type=1)
neg("fba_err_dct", "coding_type 1 (DCT) is refused as unsupported, at its byte (D15.4)", w.end(),
    "UnsupportedError", (len(w.raw()) - 1) // 8, "DCT", covers=["fba:dct"])
w = _plain(pm=2)
neg("fba_err_bap_plane", "a BAP plane (fba_paramset_mask 2) is refused as unsupported (D15.3)", w.end(),
    "UnsupportedError", 4, "BAP", covers=["fba:bap"])
w = _plain(pm=0)
neg("fba_err_mask_zero", "fba_paramset_mask 0 is an error (D15.3)", w.end(), "ParseError", 4, "paramset_mask is 0")
data = bytearray(_plain().end())
data[3] = 0xB6
neg("fba_err_bad_start_code", "a stream that does not start with 0x000001BA (D15.2)", bytes(data), "ParseError", 0,
    "bad start code")
data = _plain().end()
neg("fba_err_missing_end_code", "a stream without the end code (D15.2)", data[:-4], "ParseError", None,
    "missing end code")
w = Writer()
w.intra(1, {3: 40, 4: 20, 19: -300})
w.inter({3: 5, 4: -3, 19: 7})
data = w.end()
neg("fba_err_truncated", "a stream that ends inside an arithmetic segment (D15.2)", data[:len(data) - 6],
    "ParseError", len(data) - 6, "truncated")
data = Writer()
data.intra(0, {3: 1080, 5: 1860})
k = len(data.raw()) - 4                       # the stuffed 1 (the segment ends "…0 1 0 0 1" after 22 zeros)
bad = data.raw()[:k] + "0" + data.raw()[k + 1:]
assert data.raw()[k] == "1"
data.b = bad
neg("fba_err_emulation", "a 0 where the stuffed 1 must follow 22 zero bits (D15.9)", data.end(), "ParseError",
    k // 8, "start-code emulation", covers=["fba:emulation_prevention"])
neg("fba_err_legacy_refused", "legacy start codes refused with legacy_start_codes='refuse' (D15.2)", LEGACY,
    "ParseError", 0, "legacy", options={"legacy_start_codes": "refuse"}, covers=["opt:legacy_start_codes"])
w = Writer()
w.intra(1, {}, vis=(14, 0, 0, 0))
w.inter({}, vis=(5, 0, 0, 0))                   # viseme_select1 14 + 5 = 19: outside 0..14
neg("fba_err_corrupt_data", "corrupt arithmetic data: a decoded viseme select outside 0..14", w.end(),
    "ParseError", None, "corrupt", covers=["fba:corrupt"])
