"""The one CLI grammar (docs/cli.md), checked over every command and sub-command of ``mpeg4fa.cli.COMMANDS``
by introspecting the click objects, and the one options table (``mpeg4fa.options``, DECISIONS.md D1–D18)
applied to every command that decodes.  A new command that breaks a rule fails here with the rule's name."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import click
import pytest

from mpeg4fa import options as O
from mpeg4fa.cli import COMMANDS, LazyGroup, cli
from mpeg4fa.cli._common import InputPath, OutputPath

ROOT = Path(__file__).resolve().parents[1]
EXE = Path(sys.executable).with_name("mpeg4fa")
ALL = ("scene", "model", "stream", "decode")

#: commands that decode, read a scene or read a FAP stream -> the option-table stages they must take (whole)
STAGES: dict[str, tuple[str, ...]] = {
    "decode": ALL, "render": ALL, "web": ALL, "conformance": ALL, "batch decode": ALL, "batch render": ALL,
    "sheet": ("scene", "model", "decode"), "say": ("scene", "model", "decode"), "lipsync": ("scene", "model"),
    "quality": ("scene", "model", "stream"), "batch quality": ("scene", "model", "stream"),
    "validate": ("stream",), "batch validate": ("stream",), "info": ("scene", "stream"),
    "fap convert": ("stream",), "demo": ("decode",), "batch convert": ("stream",), "scene convert": ("scene",),
}
#: commands that read FAP streams: a truncated file's error suggests --lenient, which they must accept
READS_STREAMS = {name for name, st in STAGES.items() if "stream" in st} | {"retarget", "batch retarget"}
#: long work: --progress/--no-progress
LONG = {"decode", "render", "sheet", "say", "lipsync", "conformance", "web", "demo", "batch decode",
        "batch render", "batch quality", "batch convert", "batch validate", "batch retarget"}
#: flags the grammar reserves -> the grammar helper (``role``) that must have made them (mpeg4fa.cli._common)
RESERVED = {"-m": "model", "--model": "model", "-o": "output", "--output": "output", "--format": "format",
            "--lang": "lang", "-q": "quiet", "--quiet": "quiet", "--json": "json", "--progress": "progress",
            "--no-progress": "progress", "--host": "host", "--port": "port"}
#: spellings the grammar replaced: hidden deprecated aliases only
RETIRED = {"--voice": "--lang", "--language": "--lang", "--out": "-o/--output", "--scene": "-m/--model",
           "--verbose": "-q/--quiet (the default prints)"}


def _leaves(group: click.Group, prefix: str = "") -> list[tuple[str, click.Command]]:
    ctx = click.Context(group)
    out = []
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        path = f"{prefix}{name}"
        if isinstance(cmd, click.Group):
            out += _leaves(cmd, path + " ")
        else:
            out.append((path, cmd))
    return out


LEAVES = _leaves(cli)
BY_NAME = dict(LEAVES)


def test_every_command_is_walked():
    assert isinstance(cli, LazyGroup)
    tops = {p.split()[0] for p, _ in LEAVES}
    assert tops == set(COMMANDS)
    assert {"batch decode", "fap convert", "import obj", "scene convert", "spec fap"} <= set(BY_NAME)


def _options(cmd: click.Command) -> list[click.Option]:
    return [p for p in cmd.params if isinstance(p, click.Option)]


def _visible(cmd: click.Command) -> list[click.Option]:
    return [p for p in _options(cmd) if not p.hidden]


def _flags(cmd: click.Command) -> set[str]:
    return {o for p in _visible(cmd) for o in p.opts + p.secondary_opts}


def _problems(path: str, cmd: click.Command) -> list[str]:
    """Every grammar rule ``cmd`` breaks, as readable lines."""
    bad = []
    server = "--port" in _flags(cmd)
    for p in _options(cmd):
        spellings = p.opts + p.secondary_opts
        role = getattr(p, "role", None)
        if p.hidden:
            if role != "deprecated":
                bad.append(f"{path}: hidden option {spellings} is not a deprecated_alias")
            continue
        for s in spellings:
            want = RESERVED.get(s)
            if want and role != want:
                bad.append(f"{path}: {s} must come from the grammar helper for {want!r} (mpeg4fa.cli._common)")
            if s in RETIRED and not (s == "--out" and role == "output"):    # batch: -o, --output, --out
                bad.append(f"{path}: {s} is retired; use {RETIRED[s]} (a deprecated_alias may keep it hidden)")
        if role in ("model", "output") and not ({"-m", "--model"} <= set(p.opts) or {"-o", "--output"} <= set(p.opts)):
            bad.append(f"{path}: {spellings} must be spelled -m/--model or -o/--output")
        if role == "progress" and (p.opts != ["--progress"] or p.secondary_opts != ["--no-progress"]):
            bad.append(f"{path}: progress must be --progress/--no-progress")
        if role == "model" and not isinstance(p.type, InputPath):
            bad.append(f"{path}: -m/--model must be an InputPath")
        if role == "output" and not isinstance(p.type, OutputPath):
            bad.append(f"{path}: -o/--output must be an OutputPath")
        if any(s.endswith("-format") for s in spellings) and p.name in O.OPTIONS and p.name != "scene_format":
            bad.append(f"{path}: {spellings}: input syntaxes are --scene-format, --timing-format, ...")
        if any(s.endswith("-format") and s not in ("--scene-format", "--format") for s in spellings) and \
                p.type is not None and isinstance(p.type, click.Choice) and \
                set(p.type.choices) == {"auto", "vrml", "bt"}:
            bad.append(f"{path}: a scene syntax option must be --scene-format")
        if role == "port" and not (isinstance(p.type, click.IntRange) and p.type.min == 0 and p.type.max == 65535):
            bad.append(f"{path}: --port must be IntRange(0, 65535)")
    for p in cmd.params:   # every path is an input checked by InputPath, or an output
        if type(p.type) is click.Path:
            bad.append(f"{path}: {p.name} is a bare click.Path: use InputPath (inputs) or OutputPath (outputs)")
        if isinstance(p, click.Argument) and p.name in ("model", "scene_model") :
            bad.append(f"{path}: the face model is -m/--model, not a positional argument")
    flags = _flags(cmd)
    for opt in O.OPTIONS.values():   # a decoder option is the table's, with its spelling
        for p in _visible(cmd):
            if opt.cli in p.opts and (p.name != opt.name or opt.help.rstrip(".") not in (p.help or "")):
                bad.append(f"{path}: {opt.cli} must be the options table's (cli._decoding.decoding_options)")
    for stage in ("stream", "decode"):   # a stage's options come whole: one of its own means all of them
        own = [n for n in O.names(stage) if O.OPTIONS[n].stages == (stage,)]
        if any(O.OPTIONS[n].cli in flags for n in own):
            missing = [O.OPTIONS[n].cli for n in O.names(stage) if O.OPTIONS[n].cli not in flags]
            if missing:
                bad.append(f"{path}: has {stage} options but lacks {', '.join(missing)}")
    if not {"-q", "--quiet"} <= flags:
        bad.append(f"{path}: every command takes -q/--quiet")
    if "--json" not in flags and not server:
        bad.append(f"{path}: every command that reports takes --json")
    if "--host" in flags and not server:
        bad.append(f"{path}: --host comes with --port")
    return bad


@pytest.mark.parametrize("path", [p for p, _ in LEAVES])
def test_grammar(path):
    assert _problems(path, BY_NAME[path]) == []


@pytest.mark.parametrize("path", sorted(STAGES))
def test_decoding_commands_take_the_table(path):
    flags = _flags(BY_NAME[path])
    want = [O.OPTIONS[n].cli for n in O.names(*STAGES[path])]
    if path in ("validate", "batch validate"):
        want += ["--face", "--strict-bifs"]
    assert [w for w in want if w not in flags] == []


@pytest.mark.parametrize("path", sorted(READS_STREAMS))
def test_stream_readers_take_lenient(path):
    assert "--lenient" in _flags(BY_NAME[path])      # the truncated-file error suggests it (D14.10)


@pytest.mark.parametrize("path", sorted(LONG))
def test_long_commands_have_progress(path):
    assert {"--progress", "--no-progress"} <= _flags(BY_NAME[path])


def test_rules_catch_a_bad_command():
    """A made-up command breaking several rules: each is reported."""
    @click.command("bad")
    @click.argument("model", type=click.Path())
    @click.option("--format", "fmt", type=click.Choice(["auto", "vrml", "bt"]))
    @click.option("--voice")
    @click.option("--no-progress", is_flag=True)
    @click.option("--unmasked", type=click.Choice(["hold", "zero"]))
    def bad(model, fmt, voice, no_progress, unmasked):
        pass

    text = "\n".join(_problems("bad", bad))
    for needle in ("--format must come from", "--voice is retired", "--no-progress must come from",
                   "bare click.Path", "not a positional", "--unmasked must be the options table's",
                   "lacks --beyond", "-q/--quiet", "--json"):
        assert needle in text, needle


def test_server_style_command_is_allowed():
    from mpeg4fa.cli._common import host_port_options, quiet_option

    @click.command("serve")
    @host_port_options()
    @quiet_option
    def serve(host, port, quiet):
        pass

    assert _problems("serve", serve) == []


# ---- behaviour through the installed entry point -----------------------------------------------------------

def run(*args, cwd=None):
    return subprocess.run([str(EXE), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300)


def _truncated(tmp_path: Path) -> Path:
    mask = " ".join(["0", "0", "1"] + ["0"] * 65)
    p = tmp_path / "cut.fap"
    p.write_text(f"2.1 cut 25 2\n{mask}\n0 100\n{mask}\n")
    return p


def test_truncated_file_suggests_lenient_and_every_reader_accepts_it(tmp_path):
    cut = _truncated(tmp_path)
    r = run("info", cut)
    assert r.returncode == 2 and "--lenient" in r.stderr, r.stderr
    assert run("info", cut, "--lenient", "--json").returncode == 0
    r = run("fap", "convert", cut, tmp_path / "ok.fap", "--lenient", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["frames"] == 1
    r = run("validate", "--stream", cut, "--lenient", "--no-motion", "--json")
    assert "--lenient" not in r.stdout, r.stdout
    r = run("decode", cut, "--lenient", "-o", tmp_path / "o.npz", "-q")
    assert r.returncode == 0, r.stderr


def test_v20_divisor_on_render_and_bad_values_name_the_decision(tmp_path):
    r = run("render", tmp_path / "none.fap", "--v20-divisor", "20", "-o", tmp_path / "x.png")
    assert r.returncode == 2 and "none.fap: error: cannot read" in r.stderr, r.stderr   # the option exists
    r = run("render", tmp_path / "none.fap", "--v20-divisor", "0", "-o", tmp_path / "x.png")
    assert r.returncode == 2 and "--v20-divisor" in r.stderr
    r = run("sheet", "-m", tmp_path / "none.wrl", "-o", tmp_path / "s.png")
    assert r.returncode == 2 and "none.wrl: error: cannot read: No such file" in r.stderr, r.stderr


def test_deprecated_aliases_warn_and_work(tmp_path):
    scene = ROOT / "conformance" / "cases"
    wrl = next(scene.glob("*/scene.wrl"))
    r = run("info", wrl, "--format", "vrml", "--json")
    assert r.returncode == 0 and "--format is deprecated; use --scene-format" in r.stderr, r.stderr
    r = run("say", "hi", "--voice", "en", "-o", tmp_path / "x.txt")
    assert r.returncode == 2 and "--voice is deprecated; use --lang" in r.stderr, r.stderr


def test_api_keywords_checked():
    import mpeg4fa

    with pytest.raises(O.OptionError, match=r"did you mean 'unmasked'.*valid options: .*beyond"):
        mpeg4fa.decode(None, None, unmaskd="hold")
    with pytest.raises(TypeError):
        mpeg4fa.decode(None, None, unmaskd="hold")
    with pytest.raises(mpeg4fa.errors.ValidationError, match=r"unmasked must be one of .* \(D6\)"):
        O.check("unmasked", "never")
    with pytest.raises(mpeg4fa.errors.ValidationError, match=r"v20_divisor .* \(D14\)"):
        O.check("v20_divisor", 0)
    with pytest.raises(O.OptionError, match="load_model"):
        mpeg4fa.load_model(None, unmasked="hold")


def test_cli_round_trip_of_the_table():
    vals = {"beyond": "clamp", "mirror": True, "strict_bifs": True, "lenient": False, "v20_divisor": 20,
            "fapu": {"ES0": 69, "IRISD0": 16, "ENS0": 51, "MNS0": 30, "MW0": 50}}
    args = O.to_cli(vals)
    assert args == ["--beyond", "clamp", "--mirror", "on", "--strict-bifs", "--v20-divisor", "20", "--fapu",
                    "ES0=69,IRISD0=16,ENS0=51,MNS0=30,MW0=50"]
    back = O.from_cli({"beyond": "clamp", "mirror": "on", "strict_bifs": True, "v20_divisor": 20.0,
                       "fapu": "ES0=69,IRISD0=16,ENS0=51,MNS0=30,MW0=50"})
    assert back["mirror"] is True and back["fapu"]["MW0"] == 50 and back["v20_divisor"] == 20


def test_docs_decisions_table_is_generated():
    """docs/decoder.md holds exactly the table made from mpeg4fa.options (tools/options_table.py writes it)."""
    text = (ROOT / "docs" / "decoder.md").read_text(encoding="utf-8")
    start, end = "<!-- options-table: start -->\n", "<!-- options-table: end -->"
    assert start in text and end in text
    assert text.split(start, 1)[1].split(end, 1)[0] == O.markdown_table()
    assert set(O.OPTIONS) >= {"unmasked", "beyond", "table_units", "transform_units", "highlevel_amplitude",
                              "mirror", "fit", "range_check", "v20_divisor", "strict_bifs", "fapu", "lenient"}


def test_docs_cli_lists_every_command():
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    for path in BY_NAME:
        if not path.startswith("batch "):
            assert f"`{path}`" in text, path


def test_table_matches_decisions_options_at_a_glance(realdata):
    """Every option of DECISIONS.md's "Options at a glance" is in the table, with its decision and its values
    (default first) — read from the decisions text, not from the code."""
    import re

    text = (realdata.parent / "spec" / "DECISIONS.md").read_text(encoding="utf-8")
    glance = text.split("## Options at a glance", 1)[1]
    rows = [r for r in glance.splitlines() if r.startswith("| `")]
    assert len(rows) >= 16
    for row in rows:
        name, values, decision = [c.strip() for c in row.strip("|").split(" | ")]
        name = name.strip("`")
        opt = O.OPTIONS[name]
        assert opt.decision == decision, name
        first = re.findall(r"`([^`]*)`", values)[0]
        assert repr(opt.default).replace("'", '"') == first, (name, first)
        if opt.kind == "choice":
            assert [f'"{c}"' for c in opt.choices] == re.findall(r"`([^`]*)`", values), name


def test_render_vreng_file_with_v20_divisor(realdata, tmp_path):
    """The issue's example: `render jag.fap --v20-divisor 20` (D14) works, and divides what decode divides."""
    jag = realdata / "vreng" / "jag.fap"
    r = run("render", jag, "--v20-divisor", "20", "-o", tmp_path / "jag.png", "--size", "64", "--frame", "10", "-q")
    assert r.returncode == 0 and (tmp_path / "jag.png").stat().st_size > 0, r.stderr
    r = run("render", jag, "--v20-divisor", "20", "-o", tmp_path / "j.png", "--size", "64", "--json")
    assert json.loads(r.stdout)["frames"] == 1
