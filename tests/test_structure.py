"""The shape of the code (issue #17): no import cycle inside mpeg4fa, no module past 600 lines, the test
fixtures and fuzzers in ``mpeg4fa.testing``.

The import graph is read from the installed package's own source (its ``import`` statements, parsed with
:mod:`ast`; nothing is imported to build it).  The rule, for a module M:

* every ``import X`` / ``from X import n`` statement of M is an edge M -> X, wherever it stands: at module
  level, inside a function (a lazy import only delays the dependency; it does not remove it) and under
  ``if TYPE_CHECKING:`` (a type the module names is a dependency of its design);
* ``from pkg import n`` is an edge to the module ``pkg.n`` when that is a module, else to ``pkg``;
  relative imports are resolved against M's package;
* importing ``a.b.c`` also runs the ``__init__`` of the packages ``a.b`` on the way, so it is also an edge to
  each of those packages that M is not itself inside (``mpeg4fa`` itself is every module's package);
* imports computed at run time (``importlib.import_module`` of a string: the CLI's lazy COMMANDS table, the
  exporter and batch-task registries) are not statements and are not edges — that is how the CLI's lazy
  loading stays outside the rule, not by an exception for its modules.

A cycle is a strongly connected component of more than one module (Tarjan's algorithm).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

import mpeg4fa

PACKAGE = Path(mpeg4fa.__file__).resolve().parent
MAX_LINES = 600

# Temporary allow-lists: the edges (importer, imported module or package) whose cycles are being removed on
# other branches of issue #17.  The lead deletes these entries when merging those branches.
ALLOWED_EDGES: dict[tuple[str, str], str] = {}   # (importer, imported) -> why; empty: no cycle is allowed
# modules allowed past MAX_LINES until those branches split them (same helpers); paths relative to mpeg4fa/
ALLOWED_LONG: dict[str, str] = {}   # path under mpeg4fa/ (or "dir/*") -> why; empty: no module is allowed 600+


# ------------------------------------------------------------------------------------------------------------
def modules(root: Path, package: str = "mpeg4fa") -> dict[str, tuple[Path, bool]]:
    """Dotted name -> (file, is_package) of every ``.py`` file under ``root`` (the folder of ``package``)."""
    out: dict[str, tuple[Path, bool]] = {}
    for path in sorted(root.rglob("*.py")):
        parts = [package, *path.relative_to(root).with_suffix("").parts]
        if not all(p.isidentifier() for p in parts):
            continue                                   # not importable (a data folder's stray file)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return out


def _ancestors(name: str) -> set[str]:
    """The packages strictly between the top-level package and ``name`` (a.b.c.d -> {a.b, a.b.c})."""
    parts = name.split(".")
    return {".".join(parts[:i]) for i in range(2, len(parts))}


def import_graph(root: Path, package: str = "mpeg4fa") -> tuple[dict[str, set[str]], dict[tuple[str, str], int]]:
    """(module -> modules it imports, (importer, imported) -> line of the first such import) by the rule of
    the module docstring."""
    mods = modules(root, package)

    def known(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {m: set() for m in mods}
    where: dict[tuple[str, str], int] = {}
    for name, (path, is_pkg) in mods.items():
        own = _ancestors(name) | ({name} if is_pkg else set())
        targets: list[tuple[str, int]] = []
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                targets += [(a.name, node.lineno) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[:len(base) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets += [(f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod, node.lineno)
                            for a in node.names]
        for target, line in targets:
            if not (target == package or target.startswith(package + ".")):
                continue
            hit = known(target)
            if hit is None:
                continue
            for t in {hit} | (_ancestors(hit) - own):
                if t != name and t in mods:
                    graph[name].add(t)
                    where.setdefault((name, t), line)
    return graph, where


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (iterative Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    found.append(sorted(comp))
    return found


def _allowed(edge: tuple[str, str]) -> bool:
    src, dst = edge
    return any(src == a and (dst == b or dst.startswith(b + ".")) for a, b in ALLOWED_EDGES)


# ------------------------------------------------------------------------------------------------------------
def test_no_import_cycle_inside_mpeg4fa():
    graph, where = import_graph(PACKAGE)
    assert len(graph) > 100                            # the whole package was read
    pruned = {m: {t for t in ts if not _allowed((m, t))} for m, ts in graph.items()}
    report = []
    for comp in cycles(pruned):
        members = set(comp)
        edges = [f"    {a} -> {b} (line {where[a, b]})" for a in comp for b in sorted(pruned[a] & members)]
        report.append(" <-> ".join(comp) + "\n" + "\n".join(edges))
    assert not report, "import cycles inside mpeg4fa:\n" + "\n".join(report)


def test_allowed_cycle_edges_name_real_modules():
    mods = modules(PACKAGE)
    for src, dst in ALLOWED_EDGES:
        assert src in mods and dst in mods, (src, dst)


def test_the_cycle_finder_sees_lazy_type_only_and_package_imports(tmp_path):
    """The rule of the module docstring on a small package: each kind of edge makes the cycle it should."""
    pkg = tmp_path / "demo"
    for sub in ("", "a", "b"):
        (pkg / sub).mkdir(parents=True, exist_ok=True)
    files = {
        "__init__.py": "",
        "x.py": "def f():\n    from . import y  # lazy\n",
        "y.py": "from .x import f\n",                           # x <-> y through a function-level import
        "t.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .u import U\n",
        "u.py": "import demo.t\n",                              # t <-> u through a type-only import
        "a/__init__.py": "from .m import g\n",
        "a/m.py": "def g():\n    from demo.b.n import h\n",
        "b/__init__.py": "",
        "b/n.py": "from ..a import m\ndef h(): pass\n",          # a.m -> b.n -> a (package) -> a.m
        "solo.py": "import os\nfrom . import x\n",
        "lazy.py": "import importlib\nM = importlib.import_module('demo.solo')\n",   # not an edge
    }
    for rel, text in files.items():
        (pkg / rel).write_text(text)
    graph, _ = import_graph(pkg, "demo")
    assert sorted(cycles(graph)) == [["demo.a", "demo.a.m", "demo.b.n"], ["demo.t", "demo.u"], ["demo.x", "demo.y"]]
    assert graph["demo.lazy"] == set() and graph["demo.solo"] == {"demo.x"}


def _long_allowed(rel: str) -> bool:
    return any(rel == pat or (pat.endswith("/*") and rel.startswith(pat[:-1])) for pat in ALLOWED_LONG)


def test_no_module_past_600_lines():
    long = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).as_posix()
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES and not _long_allowed(rel):
            long[rel] = n
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_fixtures_and_fuzzers_live_in_mpeg4fa_testing():
    """Test fixtures and fuzz generators ship only in the documented subpackage ``mpeg4fa.testing``."""
    import mpeg4fa.testing as testing

    assert testing.__doc__ and "tests" in testing.__doc__
    moved = ["model/build.py", "scene/synth.py", "export/synthetic.py", "render/synthetic.py", "scene/_fuzz.py",
             "fap/_fuzz.py", "fba/_fuzz.py", "_hostile.py"]
    assert not [m for m in moved if (PACKAGE / m).exists()]
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("testing/"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and "testing" in node.module.split("."):
                # only the commands that hand fixtures to users (bench inputs, the demo) may use them
                assert rel.startswith("cli/"), f"{rel}:{node.lineno}: library module imports mpeg4fa.testing"


if __name__ == "__main__":                                  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
