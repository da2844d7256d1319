"""Regenerate the conformance cases: ``python conformance/regen.py [OUT_DIR]`` (``make conformance-regen``).

For every case of ``conformance.cases`` it writes ``cases/<name>/``: ``scene.wrl`` (or ``scene.bt``),
``stream.fap`` (when the case has a stream), ``case.toml``, and ``expected.npz`` computed by the independent
reference (``conformance/reference.py``) or ``expected_error.toml`` for a negative case.  Hand-computed
numbers of a case (DECISIONS worked examples) are checked against the reference first; a mismatch stops the
run.  Output is deterministic (fixed zip timestamps), so a regeneration without changes leaves no diff.
The coverage table in ``conformance/README.md`` (between the COVERAGE markers) is rewritten too.
"""

from __future__ import annotations

import gzip
import io
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    __package__ = "conformance"

from conformance import reference  # noqa: E402
from conformance.build import Case, ErrCase  # noqa: E402
from conformance.cases import all_cases  # noqa: E402
from conformance.emit import fap_bytes, locate, scene_text  # noqa: E402
from conformance.model import Scene, Stream  # noqa: E402

HERE = Path(__file__).resolve().parent


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """An .npz (uncompressed members, like numpy.savez) with fixed timestamps, so reruns are byte-identical."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key in arrays:
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arrays[key]), allow_pickle=False)
            info = zipfile.ZipInfo(key + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


def check_hand(c: Case, res: dict[str, np.ndarray]) -> None:
    for inst, frame, vertex, want in c.hand:
        got = res[f"points_{inst:03d}"][frame, vertex]
        if any(abs(float(g) - float(w)) > 1e-6 for g, w in zip(got, want)):
            raise SystemExit(f"{c.name}: reference {tuple(got)} != hand value {want} "
                             f"(instance {inst}, frame {frame}, vertex {vertex})")


def case_files(c: Case | ErrCase) -> tuple[dict[str, bytes], str, str | None]:
    """The input files of a case, the scene file name and the stream file name (or None)."""
    files: dict[str, bytes] = {}
    if isinstance(c.scene, Scene):
        scene_name = "scene.bt" if c.scene.fmt == "bt" else "scene.wrl"
        files[scene_name] = scene_text(c.scene).encode("utf-8")
        if getattr(c, "gzip_scene", False):
            scene_name += ".gz"
            files = {scene_name: gzip.compress(files.pop("scene.wrl"), mtime=0)}
    else:
        scene_name = "scene.wrl"
        files[scene_name] = c.scene.encode("utf-8") if isinstance(c.scene, str) else c.scene
    stream_name = None
    if getattr(c, "fba", None) is not None:
        return {**files, "stream.fba": c.fba}, scene_name, "stream.fba"
    if isinstance(c.stream, bytes) and c.stream[:3] == b"\x00\x00\x01":     # a bitstream (start code prefix)
        return {**files, "stream.fba": c.stream}, scene_name, "stream.fba"
    if c.stream is not None:
        stream_name = "stream.fap"
        files[stream_name] = fap_bytes(c.stream) if isinstance(c.stream, Stream) else c.stream
        if getattr(c, "stream_edit", None) is not None:
            edited = c.stream_edit(files[stream_name])
            if edited == files[stream_name]:
                raise SystemExit(f"{c.name}: stream_edit changed nothing")
            files[stream_name] = edited
    return files, scene_name, stream_name


def write_case(root: Path, c: Case | ErrCase) -> dict:
    d = root / c.name
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    files, scene_name, stream_name = case_files(c)
    for name, data in files.items():
        (d / name).write_bytes(data)
    positive = isinstance(c, Case)
    how = ("reference + hand-checked worked-example numbers" if positive and c.hand else
           "reference" if positive else "hand (expected error)")
    lines = [f"name = {toml_value(c.name)}", f"clause = {toml_value(c.clause)}", f"title = {toml_value(c.title)}",
             f"covers = {toml_value(sorted(set([c.clause] + list(c.covers))))}",
             f"kind = {toml_value('positive' if positive else 'negative')}",
             f"scene = {toml_value(scene_name)}"]
    if stream_name:
        lines.append(f"stream = {toml_value(stream_name)}")
    if positive:
        lines += [f"expected = {toml_value('expected.npz')}", f"tolerance = {toml_value(c.tol)}"]
    else:
        lines.append(f"expected_error = {toml_value('expected_error.toml')}")
    lines.append(f"made_by = {toml_value(how)}")
    lines.append("")
    lines.append("[options]")
    for k, v in c.options.items():
        lines.append(f"{k} = {toml_value(v)}")
    (d / "case.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    if positive:
        res = reference.decode(c.scene, c.stream, c.options)
        check_hand(c, res)
        write_npz(d / "expected.npz", res)
    else:
        e = [f"error = {toml_value(c.error)}", f"file = {toml_value(c.file)}"]
        pos = c.line_col
        if pos is None and c.at is not None:
            text = files[c.file].decode("latin-1")
            pos = locate(text, *c.at)
        if pos is not None:
            e += [f"line = {pos[0]}", f"column = {pos[1]}"]
        if getattr(c, "byte_offset", None) is not None:
            e.append(f"byte_offset = {c.byte_offset}")
        if c.contains:
            e.append(f"contains = {toml_value(c.contains)}")
        (d / "expected_error.toml").write_text("\n".join(e) + "\n", encoding="utf-8")
    return {"name": c.name, "clause": c.clause, "covers": sorted(set([c.clause] + list(c.covers))),
            "positive": positive}


def coverage_table(rows: list[dict]) -> str:
    """Markdown: clause/feature tag -> positive and negative cases."""
    tags: dict[str, tuple[list[str], list[str]]] = {}
    for r in rows:
        for t in r["covers"]:
            tags.setdefault(t, ([], []))[0 if r["positive"] else 1].append(r["name"])

    def order(t: str):
        if t.startswith("D") and t[1:].isdigit():
            return (0, int(t[1:]), t)
        return (1, 0, t)

    out = ["| clause / feature | positive cases | negative cases |", "|---|---|---|"]
    for t in sorted(tags, key=order):
        pos, neg = tags[t]
        out.append(f"| {t} | {', '.join(pos) or '–'} | {', '.join(neg) or '–'} |")
    return "\n".join(out)


def update_readme(rows: list[dict]) -> None:
    path = HERE / "README.md"
    if not path.is_file():
        return
    text = path.read_text(encoding="utf-8")
    start, end = "<!-- COVERAGE START -->", "<!-- COVERAGE END -->"
    if start not in text or end not in text:
        return
    head, rest = text.split(start, 1)
    _old, tail = rest.split(end, 1)
    n_pos = sum(r["positive"] for r in rows)
    body = (f"\n{len(rows)} cases: {n_pos} positive, {len(rows) - n_pos} negative (generated by regen.py).\n\n"
            + coverage_table(rows) + "\n")
    path.write_text(head + start + body + end + tail, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else HERE / "cases"
    root.mkdir(parents=True, exist_ok=True)
    cases = all_cases()
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise SystemExit("duplicate case names")
    for old in root.iterdir():     # drop cases that no longer exist
        if old.is_dir() and old.name not in names and (old / "case.toml").is_file():
            shutil.rmtree(old)
    rows = [write_case(root, c) for c in cases]
    if not argv:
        update_readme(rows)
    print(f"wrote {len(rows)} cases to {root}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
