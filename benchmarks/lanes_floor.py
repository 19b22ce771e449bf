"""What an adult step costs per lifetime in the work no SIMD lanes can share, replayed alone.

    python benchmarks/lanes_floor.py [--repeats 9] [--seed 5] [--count] [--out FILE.json]

Lifetimes in the lanes of one vector share only work that is the same in every lane. Each
lane still does alone what depends on its own pose and inputs: the retina at its pose (the
sampling points' coordinates and cells, the input pattern, the list of active inputs), the
pattern cache's probe and the load of the chosen expert's command, and the packed
selector's rows of its active inputs (the update of the current input's rows, the sums over
the next input's). This script records the poses and choices of one real adult life (the
bench lifetime of ``evoimrl bench``, ``paper`` preset, hand-coded reinforcers: a trace row
every step), then replays only that work (``floor``), with the kernel's own functions (the
number of experts a constant, as in the kernel), step after step of the record. Nothing
carries from one replayed step to the next but the rows and the cache, so the processor
may overlap consecutive steps, which the real chain (pose -> retina -> choice -> move ->
pose) does not allow: the replay's time per step is a lower bound on the time per
lifetime-step of any kernel that does this work per lifetime, lanes included.

Modes, alternating repeat by repeat in one process (pin it to one core: ``taskset -c 1``):

- ``real``: the same life's adulthood in the package's kernel (``kernels.adulthood_task``
  for each task, after the childhood, which is not timed);
- ``floor``; ``retina``, ``retina_probe``: only the retina, the retina and the probe;
  ``no_sums``, ``no_updates``: the floor without the sums over the next input's rows, or
  without the update of the current input's rows;
- timing only, to test why the floor is faster than the real step: ``fixed4`` (every loop
  over the active inputs 4 long, so no loop exit to guess), ``stores40`` (40 more stores per
  step, to 40 cache lines: does the store queue limit?), ``chained`` (each step's pose waits
  for the previous step's sums: does the floor's own chain limit?).

Reported, in ns per adult step: each mode (every repeat, best, median), and ``bound``:
floor + (real - floor) / 4, the time per lifetime-step if lanes did the floor's work at no
extra cost and all the rest at a quarter of its cost (4 lanes of AVX2), as if the two parts
added up. ``--count``: each part's instructions and branches per step instead, counted by
valgrind (as ``benchmarks/instruction_count.py`` counts the kernel's; about 3 minutes).
"""

from __future__ import annotations

import argparse
import sys
import time

import numba
import numpy as np
from _emit import Parser, cpu, emit, positive, ratios, spread, summary  # benchmarks/_emit.py

from evoimrl.bench import bench_steps
from evoimrl.lifetime import kernels as K

_HASH = -7046029254386353131  # kernels.adult_commands' multiplier


# what floor_replay replays (``parts``)
RETINA, PROBE, FLOOR, NO_SUMS, NO_UPDATES, FIXED4, STORES40, CHAINED = range(1, 9)
MODES = {"floor": FLOOR, "retina": RETINA, "retina_probe": PROBE, "no_sums": NO_SUMS,
         "no_updates": NO_UPDATES, "fixed4": FIXED4, "stores40": STORES40, "chained": CHAINED}


@numba.njit(_nrt=False, error_model="numpy")
def floor_replay(w, poses, ks, G, ckeys, cvals, bufs, pose, U, rng, experts, parts):
    """Replay the lane-private work of one adult step per row of ``poses`` (x, y, heading,
    cos, sin) and ``ks`` (the expert chosen there), as ``parts`` says (see MODES). ``U``: the
    update added to the rows (its first 2 N + 2 values) and, from index 8, room for the
    stores of STORES40. Returns a checksum (so no work is dropped) and the patterns stored."""
    ne = len(experts)  # a constant, as in the kernel (kernels.experts_tag)
    P = w.P
    mask = np.uint64(ckeys.shape[0] - 1)
    cur, nxt = bufs[0], bufs[1]
    n_cur = 0
    fill = 0
    acc = 0.0
    S = K.stack_scratch()
    m = 2 * ne + 2
    b = G.shape[0] - 1
    for t in range(poses.shape[0]):
        for j in range(5):
            pose[j] = poses[t, j]
        if parts == CHAINED:
            pose[0] += 0.0 * acc
        # the retina at this pose: pattern and active inputs
        n_nxt, key = K.sense_key(pose, w.raster, P[K.P_INV_RES], P[K.P_PAD], w.ahead,
                                 w.lateral, nxt, 0.0, rng)
        acc += n_nxt
        if parts == RETINA:
            continue
        # the pattern cache's probe (a new pattern is stored, its commands not computed)
        i = np.uint64((key * _HASH) >> 48) & mask
        while ckeys[i] != key:
            if ckeys[i] == -1:
                ckeys[i] = key
                fill += 1
                break
            i = (i + np.uint64(1)) & mask
        k = ks[t]
        acc += cvals[i, 4 * k] + cvals[i, 4 * k + 1] + cvals[i, 4 * k + 2] + cvals[i, 4 * k + 3]
        if parts == PROBE:
            continue
        # the selector's rows: the update of the current input's rows, the sums over the next
        if parts == FIXED4:
            n_cur = 4
            n_nxt = 4
        if parts != NO_UPDATES:
            K.row_add(G, b, U, m)
            for a in range(n_cur):
                K.row_add(G, cur[a], U, m)
        if parts != NO_SUMS:
            K._sums(G, nxt, n_nxt, S, ne)
            acc += S[0]
        if parts == STORES40:
            x = float(t)
            for j in range(40):
                U[8 + 64 * j] = x
        cur, nxt = nxt, cur
        n_cur = n_nxt
    return acc, fill


def _setup(seed: int):
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime.run import _prepare, _setting
    from evoimrl.world.world import build_world

    cfg = load_config("paper", overrides=bench_steps())
    world = build_world(cfg.world, cfg.robot)
    genome = handcoded_genome(cfg)
    tag = K.experts_tag(cfg.experts.n_experts)
    return cfg, world, genome, tag, _prepare, _setting


def record(seed: int) -> tuple[np.ndarray, np.ndarray, int]:
    """The poses (x, y, heading, cos, sin) and choices of every adult step of the bench
    lifetime with ``seed``, from a trace row per step; and the number of experts."""
    cfg, world, genome, tag, _prepare, _setting = _setup(seed)
    lane = _prepare(cfg, world, genome, seed, 1, None)
    used = K.lifetime_kernel(_setting(cfg, world, 1), lane, tag)
    tr = lane.trace[:used]
    adult = tr[tr[:, K.T_PHASE] >= 0]
    h = adult[:, K.T_HEADING]
    poses = np.ascontiguousarray(np.column_stack(
        [adult[:, K.T_X], adult[:, K.T_Y], h, np.cos(h), np.sin(h)]))
    return poses, adult[:, K.T_EXPERT].astype(np.int64), cfg.experts.n_experts


def time_both(seed: int, repeats: int) -> dict:
    cfg, world, genome, tag, _prepare, _setting = _setup(seed)
    poses, ks, ne = record(seed)
    setting = _setting(cfg, world, 0)
    steps = poses.shape[0]

    def real(i: int) -> float:  # (i: the repeat, unused: every repeat is the same life)
        lane = _prepare(cfg, world, genome, seed, 0, None)  # the recorded life
        row = K.childhood(setting, lane, tag)
        fill = np.int64(0)
        t0 = time.perf_counter()
        for ti in range(setting.tasks.shape[0]):
            fill, row = K.adulthood_task(setting, lane, ti, fill, row, tag)
        return (time.perf_counter() - t0) / steps * 1e9

    def floor(i: int, parts: int) -> float:
        lane = _prepare(cfg, world, genome, seed, 0, None)
        work = lane.work
        G = np.random.default_rng(i + 1).uniform(-1e-3, 1e-3, work.G.shape)
        ckeys, cvals = K.actor_cache(ne)
        U = np.full(8 + 64 * 40, 1e-9)
        t0 = time.perf_counter()
        floor_replay(setting, poses, ks, G, ckeys, cvals, work.bufs, work.pose, U, lane.rng, tag,
                     parts)
        return (time.perf_counter() - t0) / steps * 1e9

    modes = {"real": real, **{name: (lambda i, p=p: floor(i, p)) for name, p in MODES.items()}}
    for run in modes.values():  # the cached kernel loaded, the replay compiled
        run(-1)
    times: dict[str, list[float]] = {m: [] for m in modes}
    for i in range(repeats):
        for mode, run in modes.items():
            times[mode].append(run(i))
    out: dict = {"adult_steps": steps}
    for mode, ts in times.items():
        out[mode] = spread(ts)
    out["floor_over_real"] = ratios(times["floor"], times["real"])
    fl, re = out["floor"]["median"], out["real"]["median"]
    out["bound"] = {"median": round(fl + (re - fl) / 4, 1),
                    "best": round(out["floor"]["best"]
                                  + (out["real"]["best"] - out["floor"]["best"]) / 4, 1)}
    return out


COUNTED = (100_000, 300_000)  # replayed steps of the two counted runs (--count)


def _counted_replay(record_file: str, steps: int, parts: int) -> None:
    """Under valgrind (``--count``): the replay of the first ``steps`` recorded steps, the
    replay compiled into (or loaded from) the cache of ``NUMBA_CACHE_DIR``."""
    data = np.load(record_file)
    cfg, world, genome, tag, _prepare, _setting = _setup(5)
    setting = _setting(cfg, world, 0)
    lane = _prepare(cfg, world, genome, 5, 0, None)
    ckeys, cvals = K.actor_cache(cfg.experts.n_experts)
    replay = numba.njit(cache=True, _nrt=False, error_model="numpy")(floor_replay.py_func)
    replay(setting, data["poses"][:steps], data["ks"][:steps], np.zeros(lane.work.G.shape),
           ckeys, cvals, lane.work.bufs, lane.work.pose, np.full(8 + 64 * 40, 1e-9),
           lane.rng, tag, parts)


def count(seed: int) -> dict:
    """Instructions per replayed step of each part, counted by valgrind (the difference of
    two replays, of COUNTED steps), as ``benchmarks/instruction_count.py`` counts the
    kernel's."""
    import subprocess
    import tempfile
    from pathlib import Path

    from instruction_count import _counts, valgrind_env  # benchmarks/instruction_count.py

    poses, ks, _ = record(seed)
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        rec = str(Path(tmp) / "record.npz")
        np.savez(rec, poses=poses, ks=ks)
        env = valgrind_env(str(Path(tmp) / "cache"))
        me = [sys.executable, str(Path(__file__).resolve()), "--replay", rec]
        for name in ("retina", "retina_probe", "floor"):
            parts = MODES[name]
            subprocess.run(me + ["1000", str(parts)], env=env, check=True)  # compile
            counts = []
            for steps in COUNTED:
                cg = Path(tmp) / f"cg.{parts}.{steps}"
                subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no",
                                "--branch-sim=yes", f"--cachegrind-out-file={cg}", *me,
                                str(steps), str(parts)], env=env, check=True,
                               capture_output=True)
                counts.append(_counts(cg))
            extra = COUNTED[1] - COUNTED[0]
            out[name] = {key: round((counts[1][key] - counts[0][key]) / extra, 1)
                         for key in ("kernel", "kernel_branches")}
    return out


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--repeats", type=positive, default=9)
    p.add_argument("--seed", type=positive, default=5)
    p.add_argument("--count", action="store_true",
                   help="count each part's instructions per step with valgrind instead")
    p.add_argument("--replay", nargs=3, help=argparse.SUPPRESS)
    p.add_argument("--out", default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    if args.replay:
        _counted_replay(args.replay[0], int(args.replay[1]), int(args.replay[2]))
        return 0
    result = {"command": "python benchmarks/lanes_floor.py " + " ".join(sys.argv[1:]),
              "cpu": cpu(), "seed": args.seed}
    if args.count:
        result["instructions_per_step"] = count(args.seed)
    else:
        result.update(time_both(args.seed, args.repeats))
    return emit(result, args.out)


if __name__ == "__main__":
    sys.exit(main())
