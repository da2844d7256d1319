"""Hostile input (issue #29): every reproducer of the issue (except the node-type ones) as a regression test,
the memory budget (mpeg4fa.limits), pipes, quiet decoding, and a short run of the hostile fuzz harness
(mpeg4fa.testing.hostile; the long run is benchmarks/fuzz_hostile.py)."""

from __future__ import annotations

import io
import os
import random
import subprocess
import sys
import threading
import time
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest

from mpeg4fa.testing import hostile as H
from mpeg4fa.errors import LimitError, Mpeg4faError, ParseError, ValidationError
from mpeg4fa.fap import FapStream, format_fap, iter_fap, parse_fap, read_fap
from mpeg4fa.limits import (MAX_NUMBER_CHARS, Limits, default_limits, limits_override, parse_size,
                            set_default_limits)
from mpeg4fa.scene import load, parse, write

MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))
MASK3 = "0 0 1" + " 0" * 65
ONE_RECORD = "2.1 x 25 1\n" + MASK3 + "\n0 5\n"


def cli(*args: str, env: dict | None = None, stdin=None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([MPEG4FA, *args], capture_output=True, text=True, timeout=timeout, stdin=stdin,
                          env=None if env is None else {**os.environ, **env})


def one_line_error(p: subprocess.CompletedProcess, *parts: str) -> str:
    """The CLI contract: exit 2, one ``PATH[:line:col]: error: message`` line, no traceback."""
    err = p.stderr.strip()
    assert p.returncode == 2, (p.returncode, err[-2000:])
    assert "Traceback" not in err and len(err.splitlines()) <= 3, err[-2000:]   # message (+ caret snippet)
    first = err.splitlines()[0]
    assert ": error: " in first and len(first) < 600, first
    for part in parts:
        assert part in first, (part, first)
    return first


def timed(fn, *args, **kw):
    t0 = time.perf_counter()
    try:
        fn(*args, **kw)
    except Mpeg4faError as e:
        return time.perf_counter() - t0, e
    return time.perf_counter() - t0, None


# ------------------------------------------------------------------------------------------------ numbers

def test_fap_header_4301_nines_is_a_parse_error():
    """Reproducer: ``2.1 x 25 <4301 nines>`` raised ValueError from int()'s 4300-digit limit."""
    for tok in ("9" * 4301, "0" * 5000 + "1", "9" * 40_000):
        with pytest.raises(ParseError) as ei:
            parse_fap(f"2.1 x 25 {tok}\n")
        e = ei.value
        assert "number_of_frames" in e.msg and (e.lineno, e.colno) == (1, 10)
        assert len(e.msg) < 250                              # the token is shortened (at most 80 characters)


def test_fap_header_4301_nines_cli(tmp_path):
    f = tmp_path / "nines.fap"
    f.write_text("2.1 x 25 " + "9" * 4301 + "\n")
    one_line_error(cli("info", str(f)), f"{f}:1:10: error: number_of_frames")


@pytest.mark.parametrize("n", [40_000, 80_000])
def test_long_digit_runs_refused_in_linear_time(n):
    """Reproducer: the number regexes backtracked on a long digit run that then fails (33 s for 40k digits,
    134 s for 80k).  Now well under a second, with a short message, in every numeric position."""
    bad = "9" * n + "x"
    cases = [
        lambda: parse("#VRML V2.0 utf8\nTransform { scale " + bad + " 1 1 }"),
        lambda: parse("#VRML V2.0 utf8\nCoordinate { point [ 0 0 " + bad + " ] }"),
        lambda: parse("#VRML V2.0 utf8\nCoordinate { point [ 0 0 " + "9" * n + ".5 ] }"),
        lambda: parse("#VRML V2.0 utf8\nIndexedFaceSet { coordIndex [ 0 " + bad + " ] }"),
        lambda: parse_fap("2.1 x 25 1\n" + MASK3 + "\n0 " + bad + "\n"),
        lambda: parse_fap("2.1 x 25 1\n" + MASK3 + "\n0 " + "1" * n + ".5\n"),
        lambda: parse_fap("2.1 x " + bad + " 1\n"),
        lambda: parse_fap(bad + " x 25 1\n" + MASK3 + "\n0 5\n"),
    ]
    for case in cases:
        dt, e = timed(case)
        assert dt < 0.5, dt
        if e is not None:
            assert len(e.msg) < 300 and "9" * 81 not in str(e), e.msg[:400]
        else:                                                  # only the version token may be unknown
            pass


def test_number_length_bound_is_a_limit_error():
    tok = "1." + "0" * MAX_NUMBER_CHARS + "1"
    with pytest.raises(LimitError, match=f"limited to {MAX_NUMBER_CHARS} characters"):
        parse("#VRML V2.0 utf8\nTransform { scale " + tok + " 1 1 }")
    with pytest.raises(LimitError, match=f"limited to {MAX_NUMBER_CHARS} characters"):
        parse("#VRML V2.0 utf8\nCoordinate { point [ 0 0 " + tok + " ] }")   # the bulk path agrees
    with pytest.raises(LimitError, match=f"longer than {MAX_NUMBER_CHARS} characters"):
        parse_fap("2.1 x 25 1\n" + MASK3 + "\n0 " + tok + "\n")
    ok = "1." + "0" * (MAX_NUMBER_CHARS - 3) + "1"                  # at the bound: read
    assert parse_fap("2.1 x 25 1\n" + MASK3 + "\n0 " + ok + "\n").values[0, 2] == np.float32(1.0)


def test_messages_quote_at_most_80_characters():
    with pytest.raises(ParseError) as ei:
        parse_fap("2.1 x 25 1\n" + MASK3 + "\n0 " + "a" * 40_000 + "\n")
    assert len(ei.value.msg) < 250 and "40000 characters" in ei.value.msg
    with pytest.raises(ParseError) as ei:
        parse_fap("2.1 x 25 1\n" + "x" * 40_000 + MASK3[1:] + "\n0 5\n")
    assert len(ei.value.msg) < 250


def test_minus_zero_round_trips():
    """Reproducer: ``-0`` round-tripped to ``0``.  Scenes and .fap files keep the sign."""
    s = parse("#VRML V2.0 utf8\nTransform { translation -0 0 0 } Coordinate { point [ -0 0 -0.0 ] }")
    back = parse(write(s))
    assert np.signbit(back.roots[0].fields["translation"][0])
    assert np.signbit(back.roots[1].fields["point"][0]).tolist() == [True, False, True]
    st = parse_fap("2.1 x 25 1\n" + MASK3 + "\n0 -0\n")
    assert np.signbit(st.values[0, 2])
    text = format_fap(st)
    assert text.splitlines()[-1] == "0 -0"
    assert np.signbit(parse_fap(text).values[0, 2])


@pytest.mark.parametrize("fps", ["1e-320", "0", "-25", "4.9e-324", "1e-7", "nan", "1e999"])
def test_bad_frame_rates_refused(fps):
    """Reproducer: a frame rate of 1e-320 was accepted (duration inf, a RuntimeWarning)."""
    with pytest.raises(ParseError, match="frame_rate"):
        parse_fap(f"2.1 x {fps} 1\n" + MASK3 + "\n0 5\n")


def test_small_but_sane_frame_rate_reads():
    st = parse_fap("2.1 x 0.001 1\n" + MASK3 + "\n5 5\n")
    assert st.fps == 0.001 and np.isfinite(st.times).all()


# ------------------------------------------------------------------------------------------------- memory

def use_bomb(levels: int = 16, points: int = 10_000) -> str:
    return H.use_bomb(levels, points)


def test_use_bomb_refused_with_the_numbers(tmp_path):
    """Reproducer: a 90 KB scene of 16 doubling USE levels over one 10k-point Coordinate built 131,071
    instances (1.3e9 points) and decode/validate died of MemoryError."""
    from mpeg4fa.model import load_model

    f = tmp_path / "bomb.wrl"
    f.write_text(use_bomb())
    assert f.stat().st_size < 100_000
    dt, e = timed(load_model, f)
    assert isinstance(e, LimitError) and dt < 10
    assert "131071 mesh instances" in e.msg and "1310710000 points" in e.msg and "memory budget" in e.msg
    assert e.lineno == 3                                     # at fdp.faceSceneGraph
    stream = tmp_path / "s.fap"
    stream.write_text(ONE_RECORD)
    one_line_error(cli("decode", str(stream), "-m", str(f), "-o", str(tmp_path / "o.npz")),
                   "131071 mesh instances")
    assert not (tmp_path / "o.npz").exists()


def test_use_bomb_validate_cli(tmp_path):
    f = tmp_path / "bomb.wrl"
    f.write_text(use_bomb(12, 10_000))                      # 8191 instances, 8.2e7 points
    p = cli("validate", str(f), env={"MPEG4FA_MEMORY_BUDGET": "256M"})
    assert p.returncode in (1, 2) and "Traceback" not in p.stderr and "MemoryError" not in p.stderr


def test_budget_is_overridable():
    text = use_bomb(6, 1000)                                # 127 instances, 127000 points
    from mpeg4fa.model.facemodel import FaceModel

    FaceModel.from_scene(parse(text))                         # fits the default budget
    with pytest.raises(LimitError, match="127 mesh instances with 127000 points"):
        FaceModel.from_scene(parse(text), limits=Limits(memory_budget=1 << 20))
    with limits_override(memory_budget=1 << 20):
        assert default_limits().memory_budget == 1 << 20
        with pytest.raises(LimitError):
            FaceModel.from_scene(parse(text))
    assert default_limits().memory_budget == Limits().memory_budget
    set_default_limits(Limits(memory_budget=1 << 20))
    try:
        with pytest.raises(LimitError):
            FaceModel.from_scene(parse(text))
    finally:
        set_default_limits(None)


def test_env_budget(tmp_path):
    f = tmp_path / "b.wrl"
    f.write_text(use_bomb(6, 1000))
    s = tmp_path / "s.fap"
    s.write_text(ONE_RECORD)
    one_line_error(cli("decode", str(s), "-m", str(f), "-o", str(tmp_path / "o.npz"),
                       env={"MPEG4FA_MEMORY_BUDGET": "1M"}), "memory budget of 1048576 bytes")
    p = cli("decode", str(s), "-m", str(f), "-o", str(tmp_path / "o.npz"), env={"MPEG4FA_MEMORY_BUDGET": "lots"})
    assert p.returncode == 2 and p.stderr.startswith("error: memory budget 'lots' is not a size")


def test_parse_size_and_limits_validation():
    assert parse_size("2G") == 2 << 30 and parse_size("512M") == 512 << 20 and parse_size("4096") == 4096
    assert parse_size("1.5KiB") == 1536
    for bad in ("", "-1", "0", "x", "1e400", "9" * 50):
        with pytest.raises(ValidationError):
            parse_size(bad)
    with pytest.raises(ValidationError, match="memory_budget"):
        Limits(memory_budget=0)


def test_proto_expansion_bomb_refused():
    """PROTO doubling copies each body per instance: refused before expanding."""
    from mpeg4fa.model.facemodel import FaceModel

    text = H.proto_bomb(16, 2000)
    scene = parse(text)                                       # 65536 instances pass max_expanded_nodes
    dt, e = timed(FaceModel.from_scene, scene)
    assert isinstance(e, LimitError) and "PROTO" in e.msg and "memory budget" in e.msg and dt < 5


def test_interval_border_bomb_refused():
    """10 tables × many interval borders: the morph targets are checked against the budget."""
    from mpeg4fa.model.facemodel import FaceModel

    scene = parse(H.border_bomb(10, 5000))
    with pytest.raises(LimitError, match="morph targets"):
        FaceModel.from_scene(scene, limits=Limits(memory_budget=8 << 20))


def test_ten_tables_of_200k_borders_refused_under_the_default_budget():
    """Reproducer: 10 tables × 2·10⁵ interval borders (2·10⁶ morph targets) exhausted memory; refused from the
    field sizes, before compiling any table."""
    from mpeg4fa.testing import faces as B
    from mpeg4fa.model.facemodel import FaceModel

    sc = B.synthetic_face(n_vertices=100, faps=(3,), intervals=2)
    fdp = sc.roots[0].fields["fdp"]
    ifs = fdp.fields["faceDefTables"][0].fields["faceDefMesh"][0].fields["faceSceneGraphNode"]
    nb = 200_000
    borders = np.arange(nb) - nb // 2
    fdp.fields["faceDefTables"] = [B.face_def_tables(f, meshes=[B.face_def_mesh(ifs, borders, [0],
                                                                                 np.zeros((nb - 1, 3)))])
                                   for f in range(3, 13)]
    dt, e = timed(FaceModel.from_scene, sc)
    assert isinstance(e, LimitError) and "1999990 intervals" in e.msg and dt < 5, (dt, e)


def test_decode_checks_output_size_before_allocating():
    from mpeg4fa.animate.decoder import decode
    from mpeg4fa.testing import faces as B
    from mpeg4fa.model.facemodel import FaceModel

    model = FaceModel.from_scene(B.synthetic_face(n_vertices=10_000, faps=(3,), intervals=2),
                                 limits=Limits(memory_budget=64 << 20))
    n = 1000                                                   # 1000 frames × 10000 points × 12 B = 120 MB
    st = FapStream(fps=25.0, frame_numbers=np.arange(n), mask=np.zeros((n, 68), bool),
                   values=np.zeros((n, 68), np.float32), viseme=np.zeros((n, 4), np.int16),
                   expression=np.zeros((n, 6), np.int16))
    with pytest.raises(LimitError, match=r"decoding 1000 frames of 10000 points"):
        decode(model, st)


def test_fap_records_beyond_the_budget():
    rec = "1" + " 0" * 67 + "\n{} 0\n"
    text = "2.1 x 25 1\n" + "".join(rec.format(f) for f in range(3000))
    assert parse_fap(text).n_frames == 3000
    with pytest.raises(LimitError, match="memory budget") as ei:
        parse_fap(text, limits=Limits(memory_budget=1 << 20))
    assert ei.value.lineno is not None


def _peak_rss_of(code: str) -> tuple[int, str]:
    """(peak RSS growth in bytes over the imports, stderr) of ``code`` run in a fresh interpreter."""
    prog = ("import resource, sys\nimport mpeg4fa.fap, mpeg4fa.scene, numpy\n"
            "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
            f"{code}\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base)\n")
    p = subprocess.run([sys.executable, "-P", "-c", prog], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    return int(p.stdout.split()[-1]) * 1024, p.stderr


def test_huge_mask_line_memory_is_bounded(tmp_path):
    """Reproducer (scaled): a 10**8-token mask line.  A 6-million-token line (12 MB, under MAX_LINE) is an
    error without a token list (the old reader built one: > 400 MB); a 10**8-token line is refused by the
    line limit while reading."""
    f = tmp_path / "mask.fap"
    with open(f, "w") as out:
        out.write("2.1 x 25 1\n")
        out.write("0 " * 6_000_000 + "\n0 5\n")
    grow, _ = _peak_rss_of(
        f"from mpeg4fa.fap import read_fap\nfrom mpeg4fa.errors import ParseError\n"
        f"try:\n    read_fap({str(f)!r})\nexcept ParseError as e:\n    assert 'mask line has 6000000 tokens' in e.msg, e.msg\n"
        f"else:\n    raise SystemExit('no error')")
    assert grow < 150 << 20, grow


def test_long_line_refused_by_every_command(tmp_path):
    """Reproducer (scaled): a 2 GB line through info / fap convert / decode -o x.glb (read_fap had no size
    limit, 4-55x the input in memory).  Lines longer than MAX_LINE (16 MiB) are refused while reading."""
    f = tmp_path / "long.fap"
    with open(f, "wb") as out:
        out.write(b"2.1 x 25 1\n")
        out.write(b"0" * (17 << 20))
    for args in (["info", str(f)], ["fap", "convert", str(f), str(tmp_path / "o.fap")],
                 ["decode", str(f), "-o", str(tmp_path / "x.glb")]):
        one_line_error(cli(*args), f"{f}:2:1: error: line 2 is longer than 16777216 bytes")
    assert not (tmp_path / "o.fap").exists() and not (tmp_path / "x.glb").exists()


def test_endless_line_from_a_pipe_is_refused_early():
    """An endless line on a pipe (``yes | tr -d '\\n'``) is refused after MAX_LINE bytes, not copied whole."""
    src = subprocess.Popen(["bash", "-c", "printf '2.1 x 25 1\\n'; exec tr -d '\\n' < /dev/zero"],
                           stdout=subprocess.PIPE)
    try:
        p = cli("decode", "/dev/stdin", "-o", "/dev/null/x.npz", stdin=src.stdout, timeout=60)
    finally:
        src.kill()
        src.wait()
    assert p.returncode == 2 and "longer than 16777216 bytes" in p.stderr and "Traceback" not in p.stderr


def test_reader_memory_is_a_small_multiple_of_the_records(tmp_path):
    """read_fap reads in pieces: a file of 4e6 blank and comment lines costs no per-line arrays."""
    f = tmp_path / "blank.fap"
    f.write_bytes(b"2.1 x 25 1\n" + b"\n# c\n  \n" * 2_000_000 + (MASK3 + "\n0 5\n").encode())
    grow, _ = _peak_rss_of(f"from mpeg4fa.fap import read_fap\nassert read_fap({str(f)!r}).n_frames == 1")
    assert grow < 120 << 20, grow


# -------------------------------------------------------------------------------------------------- pipes

def test_iter_fap_and_read_fap_accept_pipes(tmp_path):
    """Reproducer: io.UnsupportedOperation from iter_fap on a pipe (``decode <(cat x.fap) -o o.npz``)."""
    text = "2.1 x 25 3\n" + "".join(f"{MASK3}\n{i} {i * 10}\n" for i in range(3))
    proc = subprocess.Popen(["cat"], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    threading.Thread(target=lambda: (proc.stdin.write(text.encode()), proc.stdin.close()), daemon=True).start()
    parts = list(iter_fap(proc.stdout, chunk=2))
    proc.wait()
    assert [p.n_frames for p in parts] == [2, 1]
    assert FapStream.concatenate(parts) == parse_fap(text)
    r, w = os.pipe()
    os.write(w, text.encode())
    os.close(w)
    with os.fdopen(r, "rb") as f:
        assert read_fap(f) == parse_fap(text)
    assert read_fap(io.StringIO(text)) == parse_fap(text)                    # text-mode objects too
    assert read_fap(H.Pipe(text.encode("latin-1"))) == parse_fap(text)


def test_decode_from_process_substitution(tmp_path):
    s = tmp_path / "s.fap"
    s.write_text(ONE_RECORD)
    out = tmp_path / "o.npz"
    p = subprocess.run(["bash", "-c", f'"{MPEG4FA}" decode <(cat "{s}") -o "{out}"'], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 0


def test_fifo_inputs(tmp_path):
    """A named pipe works for .fap files and scene files (plain and gzip)."""
    import gzip

    text = write(parse("#VRML V2.0 utf8\nTransform { translation 1 2 3 }"))
    for name, payload, reader in (("s.fap", ONE_RECORD.encode(), read_fap), ("s.wrl", text.encode(), load),
                                  ("s.wrl.gz", gzip.compress(text.encode()), load)):
        fifo = tmp_path / name
        os.mkfifo(fifo)

        def feed(path=fifo, data=payload):
            with open(path, "wb") as f:
                f.write(data)

        t = threading.Thread(target=feed, daemon=True)
        t.start()
        got = reader(fifo)
        t.join(10)
        if reader is load:
            assert got.roots[0].fields["translation"].tolist() == [1, 2, 3]
        else:
            assert got == parse_fap(ONE_RECORD)


# -------------------------------------------------------------------------------------------------- quiet

def _extreme_model(scale: float):
    from mpeg4fa.testing import faces as B
    from mpeg4fa.model.facemodel import FaceModel

    sc = B.synthetic_face(n_vertices=100, faps=(3, 19), intervals=2)
    for t in sc.roots[0].fields["fdp"].fields["faceDefTables"]:
        fdm = t.fields["faceDefMesh"][0]
        fdm.fields["displacements"] = fdm.fields["displacements"] * scale
    return FaceModel.from_scene(sc)


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_decoding_extreme_values_is_quiet(backend):
    """Reproducer: numpy overflow RuntimeWarnings escaped from animate/plan.py for extreme values.  With
    warnings as errors, the result is a positioned ValidationError (D10: no non-finite number)."""
    from mpeg4fa.animate.decoder import decode

    text = "2.1 x 25 2\n" + MASK3 + "\n0 100\n" + MASK3 + "\n1 3e38\n"
    st = parse_fap(text, "big.fap", range_check="lenient")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        decode(_extreme_model(1.0), parse_fap(ONE_RECORD), backend=backend)
        with pytest.raises(ValidationError) as ei:
            decode(_extreme_model(1e30), st, backend=backend, range_check="lenient")
        assert "float32 range" in ei.value.msg and ei.value.location() == "big.fap:5:1"
        with pytest.raises(ValidationError, match="beyond the float32 range"):
            decode(_extreme_model(1e300), st, backend=backend, range_check="lenient")


def test_cli_turns_memory_error_into_one_line(monkeypatch, capsys, tmp_path):
    import mpeg4fa.cli.info_cmd as info_cmd
    from mpeg4fa.cli import main

    def boom(*a, **k):
        raise MemoryError

    monkeypatch.setattr(info_cmd, "_fap_info", boom)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.fap").write_text("2.1 x 25 0\n")          # an input that exists: the failure is the memory
    assert main(["info", "x.fap"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: out of memory") and "Traceback" not in err


# ---------------------------------------------------------------------------------------------- harness

def test_hostile_fuzz_short_run():
    """A short run of every generator class through every reader: no foreign exception, no escaped warning,
    no slow input (the long run: benchmarks/fuzz_hostile.py)."""
    rep = H.run(n=40, seed=29, weights=(0.4, 0.1, 0.5), slow_s=3.0)
    assert rep.n_findings == 0, rep.text()
    assert min(sum(rep.inputs[(r, g)] for g in H.GENERATORS) for r in H.READERS) >= 40
    assert any(c.startswith("LimitError") for c in rep.classes)


@pytest.mark.parametrize("generator", ["long-token", "amplify"])
@pytest.mark.parametrize("reader", H.READERS)
def test_each_generator_class(generator, reader):
    for label, data in H.inputs_of(generator, reader, 6, seed=zlib.crc32(f"{generator}/{reader}".encode())):
        outcome, finding = H.run_one(reader, data, slow_s=3.0)
        assert finding is None, (label, outcome, finding)


def test_amplification_sweep_is_the_generators_whole_set():
    """run(sweep=True) takes every amplification input once: the sweep holds every input the random
    generator draws (its finite set), each once."""
    def key(label, data):
        return label, zlib.crc32(data.encode() if isinstance(data, str) else data)

    for reader in H.READERS:
        swept = [key(*x) for x in H.amplification_sweep(reader)]
        assert len(swept) == len(set(swept)), reader
        have = set(swept)
        rng = random.Random(7)
        for _ in range(20):
            label, data = H.amplifications(rng, reader)
            assert key(label, data) in have, (reader, label)


def test_sweep_run_counts_and_finds_nothing():
    rep = H.run(n=30, seed=3, readers=("fba",), sweep=True, slow_s=3.0)
    assert rep.n_findings == 0, rep.text()
    assert rep.inputs[("fba", "amplify")] == len(list(H.amplification_sweep("fba")))
    assert rep.inputs[("fba", "long-token")] + rep.inputs[("fba", "mutation")] >= 30 - rep.inputs[("fba", "amplify")]


def test_piped_fap_beyond_the_memory_spool():
    """A piped .fap larger than the in-memory spool (1 MiB) rolls over to a file and reads the same."""
    text = "2.1 big 25 0\n" + "".join(f"{H._MASK3}\n{f} 5\n" for f in range(8000))
    assert len(text) > 1 << 20
    assert read_fap(H.Pipe(text.encode())) == parse_fap(text)
