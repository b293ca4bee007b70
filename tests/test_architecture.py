"""The package's structure: layers import only downward, no cycles, no module
over 400 lines, every subpackage shipped (read from the source with ``ast``)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "mjcbf"

# Layer of each top-level module or subpackage of mjcbf (higher may import lower).
LAYERS = {
    "headless": 0, "errors": 0, "registry": 0, "version": 0, "fields": 0, "params": 0, "spec": 0,
    "shapes": 0, "tables": 0, "barriers": 0, "cells": 0, "fma": 0, "mjcf_append": 0,
    "numerics": 0,
    "vehicles": 1, "qp": 1, "models": 1,
    "world": 2, "byom": 2, "state": 2, "resolve": 2, "scene_xml": 2,
    "controllers": 3,
    "formations": 4, "scenefile": 4, "filter": 4,
    "sim": 5, "rundir": 5,
    "viz": 6, "experiments": 6, "envs": 7,
    "cli": 7,
    "__init__": 8, "__main__": 9,
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path) -> set[str]:
    """mjcbf modules imported by ``name`` (module-level and inside functions;
    ``if TYPE_CHECKING`` blocks excluded)."""
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("mjcbf"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("mjcbf"):
                subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in MODULES]
                # "from . import x" names a submodule; otherwise the module itself.
                found.update(subs)
                if len(subs) < len(node.names):
                    found.add(mod)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return {m for m in found if m in MODULES and m != name}


MODULES = _modules()


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_unit_has_a_layer():
    units = {_unit(m) for m in _modules()}
    assert units <= set(LAYERS), f"modules without a layer: {sorted(units - set(LAYERS))}"


def test_layers_import_only_downward():
    bad = []
    for name, path in _modules().items():
        src = LAYERS[_unit(name)]
        for dep in _imports(name, path):
            if _unit(dep) != _unit(name) and LAYERS[_unit(dep)] > src and dep != "mjcbf":
                bad.append(f"{name} -> {dep}")
            if dep == "mjcbf" and name != "mjcbf.__main__":
                bad.append(f"{name} -> mjcbf (the package root)")
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def test_no_import_cycles():
    mods = _modules()
    graph = {n: _imports(n, p) for n, p in mods.items()}
    # A package imports its own submodules in __init__; the reverse edge
    # (a submodule importing its package's __init__) is what closes a loop.
    state: dict[str, int] = {}
    cycles = []

    def dfs(n: str, stack: list[str]) -> None:
        state[n] = 1
        for m in graph[n]:
            if state.get(m) == 1:
                cycles.append(stack[stack.index(m):] + [m] if m in stack else [n, m])
            elif m not in state:
                dfs(m, stack + [m])
        state[n] = 2

    for n in graph:
        if n not in state:
            dfs(n, [n])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles[:10])


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_over_400_lines(path):
    assert len(path.read_text().splitlines()) <= 400


def test_every_subpackage_is_shipped():
    text = (ROOT / "pyproject.toml").read_text()
    listed = set(re.findall(r'"(mjcbf(?:\.[a-z_]+)*)"', text.split("packages =", 1)[1]
                            .split("]", 1)[0]))
    subpackages = {".".join(p.parent.relative_to(ROOT).parts) for p in PKG.rglob("__init__.py")}
    assert subpackages - listed == set(), f"not in pyproject packages: {subpackages - listed}"
