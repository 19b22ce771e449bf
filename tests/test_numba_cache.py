"""numba's cache keys a cached function on its own file only: a cached function in one file
that inlines a function of another keeps running the other's old code after that file
changes. So every cached function lives in the lifetime kernel's file, which uses nothing
compiled elsewhere."""

import ast
from pathlib import Path

import evoimrl

SRC = Path(evoimrl.__file__).parent
KERNELS = SRC / "lifetime" / "kernels.py"


def _cached_functions(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef):
            for d in node.decorator_list:
                if isinstance(d, ast.Call) and any(
                        k.arg == "cache" and isinstance(k.value, ast.Constant) and k.value.value
                        for k in d.keywords):
                    names.append(node.name)
    return names


def test_every_cached_numba_function_is_in_the_kernels_file():
    elsewhere = {str(p.relative_to(SRC)): _cached_functions(p) for p in SRC.rglob("*.py")
                 if p != KERNELS}
    assert {p: f for p, f in elsewhere.items() if f} == {}
    assert len(_cached_functions(KERNELS)) > 20  # the check looks at the right decorators


def test_the_kernels_file_imports_no_other_module_of_the_package():
    tree = ast.parse(KERNELS.read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add((node.module or "").split(".")[0] if node.level == 0 else ".")
    assert imported <= {"__future__", "collections", "ctypes", "decimal", "fractions", "math",
                        "struct", "sys", "llvmlite", "numba", "numpy"}, imported


def test_the_environment_and_the_diagnostics_use_the_kernels_compiled_functions():
    from evoimrl.envs import hexfloor
    from evoimrl.lifetime import kernels

    assert hexfloor.world_step is kernels.world_step
    assert hexfloor.world_reset is kernels.world_reset
