"""Figures come from one source (issue 18): the benchmarks record them in benchmarks/results/*.json
(benchmarks/_record.py), the docs include them in marked regions that `make figures` renders; a region that
differs from what the stored records give fails here, and docs/performance.md holds no hand-typed number."""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def rec():
    spec = importlib.util.spec_from_file_location("_record", ROOT / "benchmarks" / "_record.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_docs_regions_are_what_the_records_give():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "_record.py"), "--check"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_record_is_used_and_well_formed(rec):
    records = rec._load(rec.RESULTS)
    assert records, "no benchmarks/results/*.json"
    text = "".join(p.read_text(encoding="utf-8") for p in rec.pages())
    used = {m.group("spec").split()[0] for m in rec.REGION.finditer(text)}
    for bench, data in records.items():
        assert data["bench"] == bench
        assert bench in used or any(e["summary"] for e in data["figures"].values()), bench
        for name, e in data["figures"].items():
            assert e["machine"] in data["machines"], (bench, name)
            assert re.fullmatch(r"\d{4}-\d\d-\d\d", e["date"]), (bench, name)
            assert e["met"] == rec.goal_met(e["value"], e["goal"]), (bench, name)


def test_performance_page_has_no_hand_typed_numbers(rec):
    text = (ROOT / "docs" / "performance.md").read_text(encoding="utf-8")
    assert "<!-- figures: summary -->" in text
    outside = rec.REGION.sub("", text)
    for line in outside.splitlines():
        assert not (line.startswith("|") and re.search(r"\d", line)), f"hand-typed figure: {line}"


def test_record_merges_and_checks_goals(rec, tmp_path, monkeypatch):
    monkeypatch.setenv("MPEG4FA_RESULTS", str(tmp_path))
    rec.record("demo", "rate", 1500.0, "bit/s", goal="<= 2000", summary=True)
    rec.record("demo", "speed", 90.0, "x real time", goal=">= 100", group="speed")
    rec.record("demo", "rate", 2500.0, "bit/s", goal="<= 2000")        # recorded again: replaced
    data = json.loads((tmp_path / "demo.json").read_text())
    assert list(data["figures"]) == ["rate", "speed"]
    assert data["figures"]["rate"]["value"] == 2500.0 and data["figures"]["rate"]["met"] is False
    assert data["figures"]["speed"]["met"] is False
    m = data["machines"][data["figures"]["rate"]["machine"]]
    assert m["cpu"] and m["cores"] >= 1 and isinstance(m["flags"], list)
    monkeypatch.setenv("MPEG4FA_RESULTS", "off")
    rec.record("other", "x", 1.0, "s")
    assert not (tmp_path / "other.json").exists()


def test_goals(rec):
    assert rec.goal_met(2000, "<= 2000") is True
    assert rec.goal_met(2001, "<= 2,000") is False
    assert rec.goal_met(0, "== 0") is True
    assert rec.goal_met(3, "> 1") is True
    assert rec.goal_met(3, "half the decode speed") is None
    assert rec.goal_met(3, None) is None


def test_values_are_formatted_to_three_digits(rec):
    assert rec.fmt_value(2640.3) == "2,640"
    assert rec.fmt_value(0.48172) == "0.482"
    assert rec.fmt_value(12.345) == "12.3"
    assert rec.fmt_value(1_000_000) == "1,000,000"
    assert rec.fmt_value(0.0) == "0"
    assert rec.fmt_value(3.14159, ".1f") == "3.1"


def test_regions_are_rendered_and_checked(rec, tmp_path, monkeypatch):
    monkeypatch.setenv("MPEG4FA_RESULTS", str(tmp_path))
    rec.record("demo", "rate", 1500.0, "bit/s", goal="<= 2000", summary=True, detail="quant 1")
    rec.record("demo", "speed", 90.0, "x real time", goal=">= 100", group="speed")
    page = tmp_path / "page.md"
    page.write_text("# T\n\n<!-- figures: demo speed -->\nold\n<!-- /figures -->\n\n"
                    "<!-- figures: summary -->\n<!-- /figures -->\n")
    assert len(rec.update(check=True, results=tmp_path, files=[page])) == 2
    assert "old" in page.read_text()                                   # --check writes nothing
    rec.update(check=False, results=tmp_path, files=[page])
    text = page.read_text()
    assert "| speed | 90.0 x real time | ≥ 100 | **no** |" in text
    assert "| demo | rate | 1,500 bit/s (quant 1) | ≤ 2000 | yes |" in text
    assert "Measured on " in text and "old" not in text
    assert rec.update(check=True, results=tmp_path, files=[page]) == []
    page.write_text("<!-- figures: nosuch -->\n<!-- /figures -->\n")
    with pytest.raises(ValueError, match="nosuch"):
        rec.update(check=True, results=tmp_path, files=[page])


#: chapters whose benchmark section is made from records: (page, the section's heading, the regions it must hold)
CONVERTED = [
    ("decoder.md", "## Speed", ["decode speed", "decode deform", "decode memory", "decode reference"]),
    ("pfap.md", "## 9. Measured", ["pfap rate", "pfap latency", "pfap loss"]),
    ("live.md", "## Measured", ["live speed", "live face"]),
    ("export.md", "## Speed", ["export"]),
    ("render.md", "## Measured", ["render"]),
    ("web.md", "## Web profile", ["web demo", "web stress"]),
    ("batch.md", "## Measured", ["batch"]),
    ("rigs.md", "## Measured", ["rigs roundtrip", "rigs import"]),
    ("prosody.md", "## Measured", ["prosody"]),
    ("languages.md", "### Measured (`benchmarks/speech_audio.py`)", ["speech_audio english", "speech_audio languages"]),
    ("fap.md", "## Measured", ["read_fap", "fuzz_fap"]),
    ("scene.md", "## Fuzzing", ["fuzz_scene"]),
]


def _section(text: str, heading: str) -> str:
    """The text from the line starting with ``heading`` to the next heading of the same or a higher level."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(heading))
    level = len(heading) - len(heading.lstrip("#"))
    end = next((j for j in range(start + 1, len(lines)) if re.match(rf"#{{1,{level}}} ", lines[j])), len(lines))
    return "\n".join(lines[start:end])


@pytest.mark.parametrize("page,heading,regions", CONVERTED, ids=[c[0] for c in CONVERTED])
def test_converted_chapters_take_their_figures_from_records(rec, page, heading, regions):
    text = (ROOT / "docs" / page).read_text(encoding="utf-8")
    section = _section(text, heading)
    specs = [m.group("spec") for m in rec.REGION.finditer(section)]
    assert specs == regions, (page, specs)
    outside = rec.REGION.sub("", section)
    for line in outside.splitlines():            # a table row with a digit outside a region: typed by hand
        assert not (line.startswith("|") and re.search(r"\d", line)), f"{page}: hand-typed figure: {line}"
