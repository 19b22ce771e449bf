"""Imports run one way: errors/presets/progress/clock <- world <- config <- learners <- lifetime
<- evolution <- studies <- plots, envs, bench, CLI. Read from the source (every import, also inside
functions; ``if TYPE_CHECKING:`` blocks are annotations only and do not count)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).parents[1] / "src" / "evoimrl"

LAYERS = {
    "errors": 0, "presets": 0, "progress": 0, "clock": 0,
    "world": 1,
    "config": 2,
    "learners": 3, "genomes": 3,
    "lifetime": 4,
    "evolution": 5,
    "studies": 6,
    "plots": 7, "envs": 7, "bench": 7, "cli": 7, "__main__": 7, "compile_notice": 7,
}


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST, module: str) -> set[str]:
    """evoimrl modules imported at run time (relative imports resolved)."""
    out: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for c in child.orelse:
                    visit(c)
                continue
            if isinstance(child, ast.Import):
                out.update(a.name for a in child.names if a.name.startswith("evoimrl"))
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    pkg = module.split(".")[: -child.level]
                    base = ".".join(pkg + ([base] if base else []))
                if base.startswith("evoimrl"):
                    out.add(base)
                    out.update(f"{base}.{a.name}" for a in child.names)
            visit(child)

    visit(tree)
    return out


MODULES = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _layer(module: str) -> int | None:
    parts = module.split(".")
    if len(parts) < 2:
        return None  # the package root (version, optional registration)
    return LAYERS.get(parts[1])


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _layer(m) is not None))
def test_module_imports_only_its_layer_or_lower(module):
    own = _layer(module)
    tree = ast.parse(MODULES[module].read_text())
    bad = sorted(m for m in _imports(tree, module)
                 if m in MODULES and (_layer(m) or 0) > own)
    assert not bad, f"{module} (layer {own}) imports a higher layer: {bad}"


def test_every_module_has_a_layer():
    missing = sorted(m for m in MODULES if "." in m and _layer(m) is None)
    assert not missing, f"add these to LAYERS: {missing}"


def test_module_level_imports_have_no_cycle():
    graph = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text())
        top = ast.Module(body=[n for n in tree.body], type_ignores=[])
        # module level only: skip function and class bodies
        top.body = [n for n in top.body if not isinstance(
            n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
        graph[module] = {m for m in _imports(top, module) if m in MODULES and m != module}
    state: dict[str, int] = {}

    def dfs(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in graph[m]:
            if state.get(n) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path + [m, n]))
            if n not in state:
                dfs(n, path + [m])
        state[m] = 2

    for m in graph:
        if m not in state:
            dfs(m, [])


def test_a_layer_violation_is_detected():
    tree = ast.parse("def f():\n    from evoimrl.cli import main\n")
    assert "evoimrl.cli" in _imports(tree, "evoimrl.world.floor")
    tree = ast.parse("if TYPE_CHECKING:\n    from evoimrl.config import Config\n")
    assert _imports(tree, "evoimrl.world.floor") == set()
