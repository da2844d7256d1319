"""``mpeg4fa fap convert`` and the ``describe`` summary used by ``mpeg4fa info X.fap``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mpeg4fa.cli import main
from mpeg4fa.fap import describe, describe_text, parse_fap, read_fap

from test_fap_read import fap_text, mask_line


def test_convert_vreng_dialect(realdata, tmp_path, capsys):
    out = tmp_path / "jag21.fap"
    assert main(["fap", "convert", str(realdata / "vreng/jag.fap"), str(out), "--v20-divisor", "20"]) == 0
    err = capsys.readouterr().err
    assert "wrote" in err and "divided by 20" in err
    raw = read_fap(realdata / "vreng/jag.fap")
    conv = read_fap(out)
    assert conv.version == "2.1" and b"\r" not in out.read_bytes()
    assert np.array_equal(conv.mask, raw.mask)
    assert np.array_equal(conv.values, (raw.values.astype(np.float64) / 20).astype(np.float32))


def test_convert_greta_and_lenient(tmp_path, capsys):
    src = tmp_path / "greta.fap"
    src.write_text(fap_text([(mask_line(1, n=69), "0 0"), (mask_line(1, 3, n=69), "1 5 0 63 0 100 7")],
                            header="2.1 AU Interpolation_3.fap 25 2"))
    out = tmp_path / "out.fap"
    # the second record has one token too many: an error, then a warning under --lenient
    assert main(["fap", "convert", str(src), str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{src}:5:16: error: value line has 6 values" in err
    assert not out.exists()
    assert main(["fap", "convert", str(src), str(out), "--lenient"]) == 0
    err = capsys.readouterr().err
    assert f"{src}:5:16: warning: value line has 1 extra token" in err and "ignored (lenient" in err
    assert out.read_text().splitlines()[2] == "0 0 0 63 0"
    assert out.read_text().splitlines()[4] == "1 5 0 63 0 100"


def test_convert_strict_range(tmp_path, capsys):
    src = tmp_path / "r.fap"
    src.write_text(fap_text([(mask_line(3), "0 5000")]))
    assert main(["fap", "convert", str(src), str(tmp_path / "o.fap")]) == 0
    assert "outside its documented range 0..4320" in capsys.readouterr().err
    assert main(["fap", "convert", str(src), str(tmp_path / "o2.fap"), "--strict"]) == 2
    assert f"{src}:3:3: error: FAP 3 (open_jaw) = 5000 MNS" in capsys.readouterr().err


def test_describe_real_file(realdata):
    d = describe(read_fap(realdata / "xface/joy.fap"))
    json.dumps(d)
    assert (d["version"], d["fps"], d["frames"], d["first_frame"], d["last_frame"]) == ("2.1", 25.0, 108, 0, 107)
    assert d["duration"] == pytest.approx(108 / 25)
    assert [a["fap"] for a in d["active_faps"]] == [*range(3, 27), *range(39, 43), *range(48, 61), 63]
    jaw = d["active_faps"][0]
    assert (jaw["name"], jaw["units"], jaw["group"], jaw["group_name"]) == ("open_jaw", "MNS", 2,
                                                                           "jaw, chin, inner lip")
    assert min(a["min"] for a in d["active_faps"]) == -3622 and max(a["max"] for a in d["active_faps"]) == 1414
    text = describe_text(d)
    assert "frames    108" in text and "open_jaw" in text and "head rotation" in text


def test_describe_visemes_expressions_and_gaps():
    s = parse_fap(fap_text([(mask_line(1, 2), "0 1 10 40 0 3 63 0 0 0 0"), (mask_line(3), "5 100")]), "v.fap")
    d = describe(s)
    assert d["visemes_used"] == [{"number": 1, "label": "PP"}, {"number": 10, "label": "aa"}]
    assert d["expressions_used"] == [{"number": 3, "name": "anger"}]
    assert (d["fap1_frames"], d["fap2_frames"], d["gaps"]) == (1, 1, 4)
    assert d["duration"] == pytest.approx(6 / 25)
    text = describe_text(d)
    assert "visemes used: 1 PP, 10 aa" in text and "expressions used: 3 anger" in text and "4 skipped" in text
