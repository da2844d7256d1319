"""``mpeg4fa batch`` (issue 27): the same bytes on every engine and as each single command writes, inputs
(files, globs, CSV / JSON-lines manifests), the resumable manifest, a bad file failing only its item, the
reports."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from batch_corpus import checksums, cli, corpus, make_stream, records
from mpeg4fa.batch import TASKS, read_records, run_batch
from mpeg4fa.batch.worker import sha256_file


@pytest.fixture(scope="module")
def mixed(tmp_path_factory, realdata) -> Path:
    """4 generated streams and 2 real ones (Xface CRLF, VREng frames from 1) in one folder tree."""
    root = tmp_path_factory.mktemp("corpus")
    corpus(root / "gen", 4)
    (root / "real").mkdir()
    for name in ("vreng/eyes.fap", "xface/hate.fap"):
        shutil.copy(realdata / name, root / "real" / Path(name).name)
    return root


def test_task_table_holds_the_five_commands():
    assert {"decode", "render", "quality", "convert", "validate"} <= set(TASKS)


def test_three_engines_give_the_bytes_of_the_single_command(mixed, tmp_path):
    """decode: serial, local processes and a Dask LocalCluster write identical files, equal to `mpeg4fa
    decode` run alone on each stream (checksums)."""
    sums = {}
    for engine, extra in (("serial", ["--serial"]), ("local", ["-j", "2"]), ("dask", ["--dask", "local", "-j", "2"])):
        out = tmp_path / engine
        r = cli("batch", "decode", str(mixed / "**" / "*.fap"), "--out", str(out), *extra)
        assert r.returncode == 0, r.stderr
        assert "6 items: 6 done, 0 failed" in r.stderr and f"on {engine}" in r.stderr
        sums[engine] = checksums(out / "batch-decode.jsonl")
        for ident, sha in sums[engine].items():  # the manifest's checksums are the files' checksums
            assert sha256_file(out / Path(ident).with_suffix(".npz")) == sha
    assert sums["serial"] == sums["local"] == sums["dask"]
    assert set(sums["serial"]) == {"gen/gen_000.fap", "gen/gen_001.fap", "gen/gen_002.fap", "gen/gen_003.fap",
                                   "real/eyes.fap", "real/hate.fap"}
    for ident in ("real/eyes.fap", "gen/gen_002.fap"):
        alone = tmp_path / "alone.npz"
        r = cli("decode", str(mixed / ident), "-o", str(alone), "-q", "--no-progress")
        assert r.returncode == 0, r.stderr
        assert sha256_file(alone) == sums["serial"][ident]


def test_convert_quality_validate_match_their_commands(mixed, realdata, tmp_path):
    # convert == `mpeg4fa fap convert`
    out = tmp_path / "conv"
    r = cli("batch", "convert", str(mixed / "real" / "*.fap"), "--out", str(out), "-j", "2")
    assert r.returncode == 0, r.stderr
    for name in ("eyes.fap", "hate.fap"):
        cli("fap", "convert", str(mixed / "real" / name), str(tmp_path / name), "-q")
        assert (out / name).read_bytes() == (tmp_path / name).read_bytes()
    # quality == `mpeg4fa quality --json` (a lip-synced stream from real espeak timings, sibling timings)
    q_in = tmp_path / "q"
    q_in.mkdir()
    shutil.copy(realdata / "speech/purple_plums.json", q_in / "plums.json")
    assert cli("lipsync", str(q_in / "plums.json"), "-o", str(q_in / "plums.fap")).returncode == 0
    r = cli("batch", "quality", str(q_in / "plums.fap"), "--out", str(tmp_path / "qout"), "--serial")
    assert r.returncode == 0, r.stderr
    alone = cli("quality", str(q_in / "plums.fap"), "--timings", str(q_in / "plums.json"), "--json")
    assert (tmp_path / "qout" / "plums.quality.json").read_text() == alone.stdout
    rec = read_records(tmp_path / "qout" / "batch-quality.jsonl")["plums.fap"]
    assert rec["figures"]["bilabial_share"] == json.loads(alone.stdout)["bilabial"]["share"]
    # validate == `mpeg4fa validate --stream S --json` (the default model)
    # (two items in one process: the second reuses the parsed scene)
    r = cli("batch", "validate", str(mixed / "real" / "*.fap"), "--out", str(tmp_path / "v"), "--no-motion",
            "--serial")
    assert r.returncode == 0, r.stderr
    for name in ("eyes", "hate"):
        alone = cli("validate", "--stream", str(mixed / "real" / f"{name}.fap"), "--json", "--no-motion")
        assert (tmp_path / "v" / f"{name}.validate.json").read_text() == alone.stdout


BAD = "2.1 bad 25 2\n" + " ".join(["0", "0", "1"] + ["0"] * 65) + "\n0 100\n" + \
      " ".join(["0", "0", "1"] + ["0"] * 65) + "\n1 12x\n"


def test_bad_file_fails_its_item_only_with_its_position(tmp_path):
    src = tmp_path / "in"
    corpus(src, 3)
    bad = src / "broken.fap"
    bad.write_text(BAD)
    out = tmp_path / "out"
    r = cli("batch", "convert", str(src / "*.fap"), "--out", str(out), "-j", "2")
    assert r.returncode == 1, r.stderr
    line = f"{bad}:5:3: error:"
    assert line in r.stderr                         # printed as one positioned line
    assert "4 items: 3 done, 1 failed" in r.stderr
    recs = read_records(out / "batch-convert.jsonl")
    assert recs["broken.fap"]["state"] == "failed" and recs["broken.fap"]["error"].startswith(line)
    assert [recs[f"gen_{k:03d}.fap"]["state"] for k in range(3)] == ["done"] * 3
    assert not (out / "broken.fap").exists() and not list(out.glob(".*tmp*"))
    rows = list(csv.DictReader((out / "report.csv").open()))
    assert {r_["id"]: r_["convert_state"] for r_ in rows}["broken.fap"] == "failed"
    assert line in [r_ for r_ in rows if r_["id"] == "broken.fap"][0]["error"]
    page = (out / "report.html").read_text()
    assert f"{bad}:5:3: error:" in page and "<svg" in page
    data = json.loads((out / "report.json").read_text())
    assert data["tasks"]["convert"] == {"done": 3, "failed": 1}


def test_resume_skips_done_items_and_retry_failed(tmp_path):
    src = tmp_path / "in"
    corpus(src, 3)
    (src / "broken.fap").write_text(BAD)
    out = tmp_path / "out"
    res = run_batch("convert", [str(src / "*.fap")], out, {}, engine="serial")
    assert (res.done, res.failed, len(res.records)) == (3, 1, 4)
    again = run_batch("convert", [str(src / "*.fap")], out, {}, engine="serial")
    assert (again.done, again.skipped, again.failed, again.failed_skipped, again.records) == (3, 3, 1, 1, [])
    (src / "broken.fap").write_text(BAD.replace("12x", "12"))       # fixed: a new checksum, so it runs again
    make_stream(src / "gen_001.fap", 99)                             # changed input: redone
    (out / "gen_002.fap").unlink()                                    # lost output: redone
    third = run_batch("convert", [str(src / "*.fap")], out, {}, engine="serial")
    assert sorted(r["id"] for r in third.records) == ["broken.fap", "gen_001.fap", "gen_002.fap"]
    assert (third.done, third.failed) == (4, 0)
    (src / "broken.fap").write_text(BAD)
    run_batch("convert", [str(src / "*.fap")], out, {}, engine="serial")
    kept = run_batch("convert", [str(src / "*.fap")], out, {}, engine="serial")
    assert kept.records == [] and kept.failed_skipped == 1
    retried = run_batch("convert", [str(src / "*.fap")], out, {}, engine="serial", retry_failed=True)
    assert [r["id"] for r in retried.records] == ["broken.fap"]
    other = run_batch("convert", [str(src / "*.fap")], out, {"lenient": True}, engine="serial")
    assert len(other.records) == 4                                   # other options: nothing is "done"


def test_inputs_from_manifests_and_globs(tmp_path, realdata):
    src = tmp_path / "in"
    paths = corpus(src / "a", 2) + corpus(src / "b", 1, start=5)
    (src / "list.csv").write_text("path,id\na/gen_000.fap,first\nb/gen_005.fap,\n")
    out = tmp_path / "o1"
    res = run_batch("convert", [str(src / "list.csv")], out, {}, engine="serial")
    assert sorted(r["id"] for r in res.records) == ["b/gen_005.fap", "first"]
    assert (out / "a" / "gen_000.fap").is_file() and (out / "b" / "gen_005.fap").is_file()
    (src / "list.jsonl").write_text('# a comment\n{"path": "a/gen_001.fap", "output": "x/one.fap"}\n\n')
    res = run_batch("convert", [str(src / "list.jsonl")], tmp_path / "o2", {}, engine="serial")
    assert (tmp_path / "o2" / "x" / "one.fap").read_bytes() == paths[1].read_bytes()
    # quality: a 'timings' column
    shutil.copy(realdata / "speech/big_map.json", src / "t.json")
    assert cli("lipsync", str(src / "t.json"), "-o", str(src / "s.fap")).returncode == 0
    (src / "q.csv").write_text("path,timings\ns.fap,t.json\n")
    res = run_batch("quality", [str(src / "q.csv")], tmp_path / "o3", {}, engine="serial")
    assert res.done == 1 and res.records[0]["figures"]["phonemes"] > 10
    # errors before the batch: a pattern that matches nothing, a broken manifest (exit 2, one line)
    r = cli("batch", "convert", str(src / "nothing" / "*.fap"), "--out", str(tmp_path / "o4"))
    assert r.returncode == 2 and r.stderr.strip().endswith("error: the pattern matches no file")
    (src / "bad.jsonl").write_text('{"path": "a.fap"}\n{oops\n')
    r = cli("batch", "convert", str(src / "bad.jsonl"), "--out", str(tmp_path / "o4"))
    assert r.returncode == 2 and r.stderr.startswith(f"{src / 'bad.jsonl'}:2:2: error: not JSON")
    # a listed file that does not exist fails its item
    res = run_batch("convert", [str(paths[0]), str(src / "missing.fap")], tmp_path / "o5", {}, engine="serial")
    assert (res.done, res.failed) == (1, 1)
    assert [r["error"] for r in res.records if r["state"] == "failed"][0].startswith(f"{src / 'missing.fap'}")


def test_json_output_and_manifest_records_once(tmp_path):
    src = tmp_path / "in"
    corpus(src, 3)
    r = cli("batch", "convert", str(src), "--out", str(tmp_path / "o"), "--json", "-q", "-j", "2")
    assert r.returncode == 0 and r.stderr == ""
    data = json.loads(r.stdout)
    assert data["done"] == 3 and data["engine"] == "local" and len(data["records"]) == 3
    assert {rec["state"] for rec in data["records"]} == {"done"}
    ids = [rec["id"] for rec in records(tmp_path / "o" / "batch-convert.jsonl")]
    assert sorted(ids) == sorted(set(ids))


def test_report_merges_tasks_per_file_and_histograms(tmp_path):
    import re

    import numpy as np

    from mpeg4fa.batch.report import histogram_svg

    src = tmp_path / "in"
    corpus(src / "sub", 3)
    out = tmp_path / "out"
    run_batch("convert", [str(src / "sub" / "*.fap")], out, {}, engine="serial")            # ids gen_00k.fap
    run_batch("validate", [str(src / "sub" / "*.fap")], out, {"no_motion": True}, engine="serial", base=str(src))
    data = json.loads((out / "report.json").read_text())
    assert len(data["items"]) == 3                       # one row per input file, whatever the names
    row = data["items"][0]
    assert row["id"] == "sub/gen_000.fap" and row["states"] == {"convert": "done", "validate": "done"}
    assert (out / "sub" / "gen_000.validate.json").is_file() and (out / "gen_000.fap").is_file()
    page = (out / "report.html").read_text()
    assert "addEventListener('click'" in page and page.count("<tr class=") == 3
    assert 'data-v="12"' in page                         # numeric sort keys (frames)
    # the bars count what numpy.histogram counts over the same bins
    vals = [1, 2, 2, 3, 7, 9, 9, 9, 10]
    svg = histogram_svg(vals, "x", bins=4)
    heights = [float(h) for h in re.findall(r'height="([0-9.]+)"><title>', svg)]
    counts = [int(c) for c in re.findall(r": (\d+)</title>", svg)]
    assert counts == np.histogram(vals, bins=4)[0].tolist()
    assert heights.index(max(heights)) == counts.index(max(counts))
