"""Positive cases for D14: every .fap dialect feature on the same small model."""

from __future__ import annotations

from .build import MNS, Case, one_face, shapes, stream
from .cases_core import line_table
from .model import Mesh, MeshEntry, Table

CASES: list[Case] = []


def dialect_model():
    m = Mesh("Mouth", [(float(i), 0.0, 0.0) for i in range(5)], [[0, 1, 2, 3], [1, 4, 2]])
    return one_face([line_table(3, m, 0, (0, -0.001, 0)), line_table(4, m, 1, (0, -0.002, 0.001)),
                     line_table(19, m, 2, (0, -0.01, 0)),
                     Table(1, 4, meshes=[MeshEntry(m, [0, 63], [3], [(0, 0, 0.01)])]),
                     Table(2, 5, meshes=[MeshEntry(m, [0, 63], [4], [(0.01, 0, 0)])])], shapes(m))


BASE = [(0, {3: 120, 4: -40}), (1, {19: 300}), (2, {3: 200, 4: 60, 19: -50}, (4, 0, 63, 0)),
        (4, {4: 10}, None, (5, 30, 0, 0, 0, 0)), (5, {3: 0})]

DIALECTS = {
    "comments_blank_lines": ({"comments": True},
                             "'#' comment lines and blank lines before the header and between lines"),
    "crlf": ({"line_end": "\r\n"}, "CRLF line ends"),
    "cr": ({"line_end": "\r"}, "CR line ends"),
    "bom": ({"bom": True}, "UTF-8 byte-order mark"),
    "latin1_name": ({"latin1": True, "name": "t\u00eate_anim\u00e9e"}, "not UTF-8: decoded as Latin-1 (name kept)"),
    "tabs": ({"tabs": True}, "tab separators"),
    "mask69": ({"mask69": True}, "Greta's 69th mask token 0"),
    "decimal_frames": ({"decimal_frames": True}, "frame numbers written as '12.0'"),
    "exponent_values": ({"exponent_values": True}, "values with exponents (1.2e2)"),
    "name_spaces": ({"name": "AU Interpolation_3.fap"}, "a header name with a space"),
    "name_windows_path": ({"name": r"C:\Users\balci\Work\FACE\exml2fap\files\TempFile"}, "a Windows path as name"),
    "count_placeholder": ({"header_count": 10000}, "number_of_frames 10000 (VIS-ENC placeholder): warning only"),
    "version_2_2": ({"version": "2.2"}, "version 2.2 read like 2.1"),
    "version_unknown": ({"version": "2.7"}, "an unknown version: warning, read as 2.1"),
    "version_2_0": ({"version": "2.0"}, "version 2.0, v20_divisor=1 (default): values not scaled"),
}
for key, (dialect, title) in DIALECTS.items():
    CASES.append(Case(f"d14_{key}", "D14", title, dialect_model(), stream(25, BASE, **dialect),
                      covers=["D14", f"fap:{key}"] + (["D6"] if key == "comments_blank_lines" else []),
                      hand=[(0, 0, 0, (0.0, -120 * MNS * 0.001, 0.0))]))

CASES.append(Case("d14_v20_divisor", "D14", "version 2.0 with v20_divisor=20: FAP 3 value 200 gives P = 10",
                  dialect_model(), stream(25, [(0, {3: 200}), (1, {3: 200}, (4, 0, 63, 0))], version="2.0"),
                  options={"v20_divisor": 20}, covers=["D14", "opt:v20_divisor", "fap:version_2_0"],
                  hand=[(0, 0, 0, (0.0, -10 * MNS * 0.001, 0.0)), (0, 1, 3, (3.0, 0.0, 0.63))]))
CASES.append(Case("d14_v20_divisor_ignores_21", "D14", "v20_divisor=20 leaves a version 2.1 file unscaled",
                  dialect_model(), stream(25, [(0, {3: 200})]), options={"v20_divisor": 20},
                  covers=["D14", "opt:v20_divisor"], hand=[(0, 0, 0, (0.0, -200 * MNS * 0.001, 0.0))]))
CASES.append(Case("d14_greta_single_fap1", "D14", "Greta's single-value FAP 1: v means (v, 0, 63, 0)",
                  dialect_model(),
                  stream(25, [(0, {}, (0, 0, 63, 0)), (1, {3: 100}, (4, 0, 63, 0)),
                              (2, {}, (4, 0, 63, 0), (5, 63, 0, 0, 0, 0))], greta_fap1=True),
                  covers=["D14", "fap:greta_fap1", "D5"],
                  hand=[(0, 0, 3, (3.0, 0.0, 0.0)), (0, 1, 3, (3.0, 0.0, 0.63)), (0, 2, 4, (4.63, 0.0, 0.0))]))
CASES.append(Case("d14_decimal_values", "D14", "decimal FAP values (fractions) are kept",
                  dialect_model(), stream(25, [(0, {3: 12.5, 4: -0.25, 19: 1e-3}), (3, {3: 1024.75})]),
                  covers=["D14", "fap:decimal_values"], hand=[(0, 0, 0, (0.0, -12.5 * MNS * 0.001, 0.0))]))
CASES.append(Case("d14_fps_decimal", "D14", "a decimal frame rate (29.97): time = frame / fps",
                  dialect_model(), stream(29.97, [(0, {3: 1}), (7, {3: 2}), (100, {3: 3})]),
                  covers=["D14", "D6", "fap:fps_decimal"]))

# D14.10: the lenient reader mode (a reader option of mpeg4fa: ``lenient=True`` / ``--lenient``).
LENIENT = [(0, {3: 120, 4: -40}), (1, {19: 300})]
CASES.append(Case("d14_lenient_truncated_record", "D14", "lenient: a truncated last record (mask line only) is "
                  "dropped with a warning", dialect_model(), stream(25, LENIENT), options={"lenient": True},
                  covers=["D14", "fap:lenient"], hand=[(0, 0, 0, (0.0, -120 * MNS * 0.001, 0.0))],
                  stream_edit=lambda b: b + b.split(b"\n")[1] + b"\n"))
CASES.append(Case("d14_lenient_extra_tokens", "D14", "lenient: extra tokens at the end of a value line are ignored",
                  dialect_model(), stream(25, LENIENT), options={"lenient": True}, covers=["D14", "fap:lenient"],
                  stream_edit=lambda b: b.replace(b"\n1 300\n", b"\n1 300 17 -4\n")))
CASES.append(Case("d14_lenient_mask69", "D14", "lenient: a 69th mask token other than 0 is ignored",
                  dialect_model(), stream(25, LENIENT), options={"lenient": True}, covers=["D14", "fap:lenient"],
                  stream_edit=lambda b: b.replace(b" 0\n0 120", b" 0 1\n0 120")))
