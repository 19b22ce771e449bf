"""Two groups of 4 lanes stepped in one loop, phase by phase, against the two one after the
other.

    python benchmarks/lanes_two_groups.py [--repeats 7] [--out FILE.json]

A lane step is one chain of dependent work shared by its 4 lanes (the logits, the softmax
and its exps, the choice, the move, the retina, the rows, the TD error, the next logits):
two groups of 4 have two independent chains, which the processor could overlap if their
work is interleaved. ``adult_two_groups`` is ``benchmarks/lanes.py``'s ``adult_lanes``
(the kernel's loop) rewritten by this script: each statement of the step that touches a
group's own values is followed by the same statement for the second group (its lanes
4-7, its own lane-major arrays), so the two groups' phases alternate within each step; the
rest is shared. Each lane keeps its generator and arrays, so each of the 8 lives is its life
alone (``same_lives``, checked against ``kernels.adulthood_task``). Timed: the adulthood of
8 lives (after their childhoods, not timed) as two groups one after the other
(``one_then_other``: ``adult_lanes`` twice per task) and interleaved (``interleaved``),
alternating repeat by repeat in one process (pin it: ``taskset -c 1``); ns per
lifetime-step. The loops compile in this process (about two minutes).
"""

from __future__ import annotations

import ast
import inspect
import re
import sys
import textwrap
import time

import lanes as LN  # benchmarks/lanes.py
import numba
import numpy as np
from _emit import Parser, cpu, emit, positive, ratios, spread, summary  # benchmarks/_emit.py

from evoimrl.lifetime import kernels as K

# values the two groups share (the setting, the task, the step counter and buffer parity)
SHARED = {"w", "r", "P", "experts", "ne", "ti", "t", "p", "task", "size", "margin", "scale",
          "step", "entropic", "reward", "decay_a", "decay_v", "ablate", "li", "j", "zero"}
LANE = re.compile(r"^([a-zA-Z_]+?)([0-3])$")


def _group_names(fn: ast.FunctionDef) -> set[str]:
    """The function's parameters and assigned names that belong to one group."""
    names = {a.arg for a in fn.args.args}
    for node in ast.walk(fn):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
    return names - SHARED


class _Rename(ast.NodeTransformer):
    def __init__(self, names: set[str]) -> None:
        self.names = names

    def visit_Name(self, node: ast.Name) -> ast.Name:
        if node.id in self.names:
            m = LANE.match(node.id)
            node.id = f"{m.group(1)}{int(m.group(2)) + 4}" if m else f"{node.id}_b"
        return node


def _uses(stmt: ast.stmt, names: set[str]) -> bool:
    return any(isinstance(n, ast.Name) and n.id in names for n in ast.walk(stmt))


def _twice(body: list[ast.stmt], names: set[str]) -> list[ast.stmt]:
    """Each statement, then its copy for the second group if it touches a group's values."""
    out: list[ast.stmt] = []
    for stmt in body:
        out.append(stmt)
        if _uses(stmt, names):
            out.append(_Rename(names).visit(ast.parse(ast.unparse(stmt)).body[0]))
    return out


def two_groups_source() -> str:
    """The source of ``adult_two_groups``, made from ``lanes.adult_lanes``."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(LN.adult_lanes.py_func)))
    fn = tree.body[0]
    fn.decorator_list = []
    names = _group_names(fn)
    fn.name = "adult_two_groups"
    params = [a.arg for a in fn.args.args if a.arg != "ablate"]
    fn.args.args = [ast.arg(a) for a in params] + [
        ast.arg(_Rename(names).visit(ast.Name(a, ast.Load())).id) for a in params
        if a in names]
    fn.args.defaults = []
    body = []
    for stmt in fn.body:
        if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant):
            continue  # the docstring
        if isinstance(stmt, ast.For) and ast.unparse(stmt.iter) == "range(r.steps)":
            stmt.body = _twice(stmt.body, names)
            body.append(stmt)
        elif isinstance(stmt, ast.Return):  # both groups' (patterns, rows)
            b = _Rename(names).visit(ast.parse(ast.unparse(stmt.value)).body[0].value)
            stmt.value = ast.Tuple([stmt.value, b], ast.Load())
            body.append(stmt)
        else:
            body.extend(_twice([stmt], names))
    # ablate is fixed at 0: every part of the step
    fn.body = [ast.parse("ablate = 0").body[0], *body]
    return ast.unparse(ast.fix_missing_locations(tree))


def compiled():
    namespace = dict(vars(LN))
    exec(compile(two_groups_source(), "<adult_two_groups>", "exec"), namespace)  # noqa: S102
    return numba.njit(_nrt=False, error_model="numpy")(namespace["adult_two_groups"])


def time_modes(repeats: int) -> dict:
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import _prepare, _setting
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=LN.bench_steps())
    world = build_world(cfg.world, cfg.robot)
    setting = _setting(cfg, world, 0)
    genome = handcoded_genome(cfg)
    tag = K.experts_tag(cfg.experts.n_experts)
    adult = len(world.tasks) * cfg.lifetime.adulthood_steps_per_task
    two = compiled()
    zeros4 = (np.int64(0),) * 4

    def eight(i: int) -> tuple:
        lanes = tuple(_prepare(cfg, world, genome, 10 * i + j + 1, 0, None) for j in range(8))
        for L in lanes:
            K.childhood(setting, L, tag)
        return lanes[:4], lanes[4:]

    def scratch():
        return tuple(np.zeros(K.STACK_SCRATCH) for _ in range(4))

    def one_then_other(a, b) -> None:
        sa, sb = scratch(), scratch()
        fa = ra = fb = rb = zeros4
        for ti in range(len(world.tasks)):
            fa, ra = LN.adult_lanes(setting, a, ti, fa, ra, tag, *sa)
            fb, rb = LN.adult_lanes(setting, b, ti, fb, rb, tag, *sb)

    def interleaved(a, b) -> None:
        sa, sb = scratch(), scratch()
        fa = ra = fb = rb = zeros4
        for ti in range(len(world.tasks)):
            (fa, ra), (fb, rb) = two(setting, a, ti, fa, ra, tag, *sa, b, fb, rb, *sb)

    def alone(a, b) -> None:
        for L in (*a, *b):
            fill, row = np.int64(0), np.int64(0)
            for ti in range(len(world.tasks)):
                fill, row = K.adulthood_task(setting, L, ti, fill, row, tag)

    def life(L) -> list:
        return [L.successes.tolist(), L.curves.tolist(), L.decisions.tolist(), L.SU.tolist(),
                L.su.tolist(), str(L.rng.bit_generator.state), L.child.diverged.tolist()]

    modes = {"alone": alone, "one_then_other": one_then_other, "interleaved": interleaved}
    t0 = time.perf_counter()
    for run in modes.values():
        run(*eight(0))  # compiled
    first = time.perf_counter() - t0
    times: dict[str, list[float]] = {m: [] for m in modes}
    same = True
    for i in range(1, repeats + 1):
        lives = {}
        for mode, run in modes.items():
            a, b = eight(i)
            t = time.perf_counter()
            run(a, b)
            times[mode].append((time.perf_counter() - t) / (8 * adult) * 1e9)
            lives[mode] = [life(L) for L in (*a, *b)]
        same = same and lives["alone"] == lives["one_then_other"] == lives["interleaved"]
    out: dict = {"adult_steps_per_lifetime": adult, "first_call_s": round(first, 1)}
    for mode, ts in times.items():
        out[mode] = spread(ts)
    out["interleaved_over_one_then_other"] = ratios(times["interleaved"], times["one_then_other"])
    out["same_lives"] = same
    return out


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--repeats", type=positive, default=7)
    p.add_argument("--source", action="store_true", help="print the generated loop and stop")
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    if args.source:
        print(two_groups_source())
        return 0
    result = {"command": "python benchmarks/lanes_two_groups.py " + " ".join(sys.argv[1:]),
              "cpu": cpu()}
    result.update(time_modes(args.repeats))
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
