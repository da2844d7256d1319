"""The authoring registry of effect kinds (issue #17): one module per recipe kind in ``mpeg4fa.authoring.kinds``,
one table (``KINDS``) that the recipes are checked against and the table builder dispatches through; no import
cycle inside ``mpeg4fa.authoring`` (found from the modules' own import statements) and no module past 600 lines."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import mpeg4fa.authoring as authoring
from mpeg4fa.errors import ValidationError

ROOT = Path(authoring.__file__).parent


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(ROOT.rglob("*.py")):
        rel = p.relative_to(ROOT.parent.parent).with_suffix("")
        name = ".".join(rel.parts)
        out[name[:-len(".__init__")] if name.endswith(".__init__") else name] = p
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The mpeg4fa.authoring modules ``name`` imports (at any depth of the file, TYPE_CHECKING blocks aside)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for b in node.body for n in ast.walk(b)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            base = pkg
            for _ in range(node.level - 1):
                base = base.rsplit(".", 1)[0]
            mod = (base + "." + node.module if node.module else base) if node.level else node.module
            for a in node.names:
                for cand in (f"{mod}.{a.name}", mod):
                    if cand in known:
                        out.add(cand)
                        break
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
    out.discard(name)
    return out


def test_every_recipe_kind_has_one_registered_module():
    from mpeg4fa.authoring import kinds, recipes

    assert tuple(kinds.KINDS) == recipes.KINDS
    for kind, fn in kinds.KINDS.items():
        mod = importlib.import_module(fn.__module__)
        assert mod.__name__ == f"mpeg4fa.authoring.kinds.{kind}" and fn.__name__ == "build"
    used = {r["kind"] for r in recipes.load_fap_recipes().values()}
    assert used <= set(kinds.KINDS)


def test_an_unknown_kind_is_a_validation_error():
    from mpeg4fa.authoring import kinds

    with pytest.raises(ValidationError, match="unknown recipe kind 'wobble'"):
        kinds.build(None, {"fap": 3, "kind": "wobble"})


def test_no_import_cycle_and_no_long_module_in_authoring():
    mods = _modules()
    known = set(mods)
    graph = {m: _imports(m, p, known) for m, p in mods.items()}
    # a package's __init__ is imported by its submodules implicitly; edges into a package count as imports of it
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            if n.startswith(m + "."):       # a package importing its own submodules is no cycle
                continue
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n):] + [n] if n in stack else [m, n])
            elif n not in state:
                visit(n, stack + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert cycles == []
    long = {m: n for m, p in mods.items() if (n := len(p.read_text(encoding="utf-8").splitlines())) >= 600}
    assert long == {}
