"""Two versions of the lifetime kernel timed against each other, alternating.

    python benchmarks/kernel_ab.py BEFORE AFTER [--rounds R] [--set SECTION.KEY=VALUE ...]
                                   [--preset NAME] [--in-process] [--out FILE.json]
                                   [--env-before NAME=VALUE ...] [--env-after NAME=VALUE ...]

BEFORE and AFTER are each a git revision of this repository (checked out into a temporary
worktree, its kernel compiled there first: 2 to 7 minutes each) or a directory holding a
checkout (its ``src/`` is used as it is, so compile it beforehand, e.g. with
``PYTHONPATH=DIR/src python -m evoimrl.lifetime.warm``). Each round runs
``evoimrl bench --no-compile --json`` once with BEFORE's sources, then once with AFTER's, in
fresh processes, so a slow spell of the machine hits both; the machine should be otherwise
idle. Prints one JSON object (and writes it to ``--out``): per version its ``ns_per_step`` and
``ns_per_step_single`` of every round, their medians, and the ratio of the medians.

``--env-before`` / ``--env-after`` set environment variables for one side's processes only
(its compile too, when it is a revision; not PYTHONPATH, which this script sets): e.g. the
same checkout as both, AFTER with ``NUMBA_SLP_VECTORIZE=1`` and a ``NUMBA_CACHE_DIR`` of its
own, times a code-generation option of numba (compile AFTER's kernel in that environment
beforehand). numba's cache index does not key on such options, so one checkout as both sides
with environments that differ in a ``NUMBA_*`` variable is refused unless they differ in
``NUMBA_CACHE_DIR``; ``--env-after EVOIMRL_AOT=0`` alone times numba's kernels against those
built ahead of time (:mod:`evoimrl.lifetime.aot`).

``--in-process``: one process instead, with BEFORE's package and AFTER's
``lifetime/kernels.py`` loaded beside it as a module of its own, lives the bench lifetime
(hand-coded reinforcers) ``R`` times with each kernel, lifetime by lifetime in alternating
order, each life with its own seed and the same seed for both kernels. Each pair of lives is
then a few tenths of a second apart, so the pair meets the same machine (a machine whose speed
drifts from minute to minute, or differs from core to core, otherwise hides a change of a
few per cent); ``same_lives`` says whether the two kernels lived them bit for bit alike. It
needs the two kernels to take the same arguments (``Setting``, ``Lane`` and their parts with
the same fields). AFTER's kernel compiles in that process the first time (5-10 minutes):
the module is a copy of AFTER's file in the user's cache directory
(``~/.cache/evoimrl/kernel_ab/``), where numba caches it, so AFTER's own cache is not touched.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _emit import Parser, cpu, emit, positive, refuse, summary  # benchmarks/_emit.py

ROOT = Path(__file__).resolve().parent.parent


def _last_line(stderr: str) -> str:
    """A failed child's last line on stderr (its one-line refusal, or the end of its error)."""
    return (stderr.strip().splitlines() or ["(no message)"])[-1]


def _env(src: Path, env_extra: dict[str, str]) -> dict[str, str]:
    """This process's environment, with one side's variables and its ``src`` as PYTHONPATH."""
    return dict(os.environ, **env_extra, PYTHONPATH=str(src))


def _bench(src: Path, label: str, extra: list[str], env_extra: dict[str, str]) -> dict:
    env = _env(src, env_extra)
    out = subprocess.run([sys.executable, "-m", "evoimrl", "bench", "--no-compile", "--json",
                          *extra], env=env, capture_output=True, text=True)
    if out.returncode != 0:  # (e.g. an option the checkout's own bench refuses)
        print(f"{Path(sys.argv[0]).name}: evoimrl bench of {label} failed: "
              f"{_last_line(out.stderr)}",
              file=sys.stderr)
        raise SystemExit(1)
    return json.loads(out.stdout)


_CHECK = """import sys
from evoimrl.bench import bench_steps
from evoimrl.config import ConfigError, load_config
try:
    load_config(sys.argv[1], overrides=(*bench_steps(), *sys.argv[2:]))
except ConfigError as e:
    print(e, file=sys.stderr)
    sys.exit(2)
"""


def _config_refusal(src: Path, preset: str, sets: list[str]) -> str | None:
    """Why the package in ``src`` refuses the bench lifetime of ``preset`` with ``sets``
    (one line), or None."""
    out = subprocess.run([sys.executable, "-c", _CHECK, preset, *sets],
                         env=dict(os.environ, PYTHONPATH=str(src)), capture_output=True,
                         text=True)
    if out.returncode == 0:
        return None
    return _last_line(out.stderr)


def _numba_options_share_a_cache(before: dict[str, str], after: dict[str, str]) -> bool:
    """Whether two environments of one checkout (each side's variables over this process's)
    differ in a numba option (``NUMBA_*``) but not in ``NUMBA_CACHE_DIR``, or share an
    ``EVOIMRL_AOT_DIR``: both sides would load the kernel compiled first (the kernels built
    ahead of time, :mod:`evoimrl.lifetime.aot`, live in the numba cache's folder unless
    ``EVOIMRL_AOT_DIR`` is set). Other variables (``EVOIMRL_AOT``, say) leave the machine code
    alone."""
    before, after = {**os.environ, **before}, {**os.environ, **after}
    differ = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    if not any(k.startswith("NUMBA_") for k in differ):
        return False
    return (before.get("NUMBA_CACHE_DIR") == after.get("NUMBA_CACHE_DIR")
            or bool(before.get("EVOIMRL_AOT_DIR"))
            and before.get("EVOIMRL_AOT_DIR") == after.get("EVOIMRL_AOT_DIR"))


def _environment(items: list[str], option: str) -> dict[str, str]:
    """``NAME=VALUE`` items as a dict; a malformed one, or PYTHONPATH (which this script sets
    for each side), is refused in one line."""
    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            refuse(f"{option}: must be NAME=VALUE (a name of letters A-Z, a-z, digits and _, "
                   f"not starting with a digit, then =), got {item!r}")
        if name == "PYTHONPATH":
            refuse(f"{option}: PYTHONPATH is set by kernel_ab.py for each side (its src)")
        out[name] = value
    return out


def _terminated(signum, frame) -> None:  # noqa: ARG001 (a signal handler's arguments)
    """SIGTERM as SystemExit, so that the worktrees made for revisions are removed."""
    raise SystemExit(128 + signum)


def _revision(ref: str) -> str | None:
    """The short commit of ``ref`` in this repository, or None when it names none."""
    out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "--verify", "--quiet",
                          f"{ref}^{{commit}}"], capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else None


def _source(ref: str, tmp: Path, name: str, compile: bool = True,
            env_extra: dict[str, str] | None = None) -> tuple[Path, str]:
    """The ``src`` directory of a checkout, and its label (the revision; ``-dirty`` when a
    directory's checkout has uncommitted changes). A revision is checked out and, with
    ``compile``, its kernel compiled."""
    if Path(ref).is_dir():
        rev = subprocess.run(["git", "-C", ref, "describe", "--always", "--dirty"],
                             capture_output=True, text=True).stdout.strip()
        where = str(Path(ref).resolve())
        return Path(ref).resolve() / "src", f"{where} ({rev})" if rev else where
    rev = _revision(ref)
    tree = tmp / name
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev],
                   check=True, capture_output=True)
    if compile:
        env = _env(tree / "src", env_extra or {})
        print(f"compiling the kernel of {rev} ...", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "evoimrl.lifetime.warm"], env=env, check=True)
    return tree / "src", rev


def _in_process(srcs: list[tuple[Path, str]], args: argparse.Namespace) -> dict:
    """``--in-process``: the alternating lives in one process with BEFORE's package."""
    (before, b_label), (after, a_label) = srcs
    env = dict(os.environ, PYTHONPATH=str(before))
    differs = _differing_argument(before, after)
    if differs:
        refuse(f"--in-process: {differs} differs between the two kernels; time them in "
               "separate processes (without it)")
    sets = [a for s in args.set for a in ("--set", s)]
    print(f"{args.rounds} lives with each kernel in one process (AFTER's kernel compiles "
          "there the first time: 5-10 minutes) ...", file=sys.stderr)
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), args.before,
                          args.after, "--lives",
                          str(private_copy(after)), "--rounds",
                          str(args.rounds), "--preset", args.preset, *sets], env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        tail = _last_line(out.stderr)
        if out.returncode == 2:  # a refusal, already one line naming this script
            print(tail, file=sys.stderr)
            raise SystemExit(2)
        refuse(f"the in-process comparison failed: {tail}")
    return {"preset": args.preset, "set": args.set, "rounds": args.rounds,
            "in_process": True, "machine": cpu(), "cpus": os.cpu_count(),
            "before": b_label, "after": a_label, **json.loads(out.stdout.strip().splitlines()[-1])}


def _kernels_file(src: Path) -> Path:
    return src / "evoimrl" / "lifetime" / "kernels.py"


def private_copy(after: Path) -> Path:
    """AFTER's ``kernels.py`` copied into a directory of its own under the user's cache
    directory, named by the file's content, for ``--in-process`` to load as a module of
    another name. numba names a function's cache index by the source file and the function,
    not by the module, so the renamed module loaded from AFTER's own file would add entries
    to AFTER's index that the package cannot load; from the copy, numba caches beside the
    copy (and a second comparison with the same kernel loads it from there)."""
    import hashlib
    import shutil

    src = _kernels_file(after)
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    home = base / "evoimrl" / "kernel_ab" / hashlib.sha256(src.read_bytes()).hexdigest()[:16]
    home.mkdir(parents=True, exist_ok=True)
    copy = home / "evoimrl_after_kernels.py"
    if not copy.exists():
        shutil.copy2(src, copy)
    return copy


def _kernels_module(path: Path, name: str):
    """The kernel module's file ``path`` as module ``name`` (numba compiles nothing until a
    kernel is called)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _differing_argument(before: Path, after: Path) -> str | None:
    """The first named tuple of BEFORE's kernel module that AFTER's lacks or defines with
    other fields (the arguments ``--in-process`` converts), or None."""
    try:
        b = _kernels_module(_kernels_file(before), "_kab_before")
        a = _kernels_module(_kernels_file(after), "_kab_after")
    except Exception as e:  # noqa: BLE001 (a broken checkout: say so in one line)
        return f"loading the kernels ({type(e).__name__}: {e})"
    for name, cls in vars(b).items():
        if isinstance(cls, type) and issubclass(cls, tuple) and hasattr(cls, "_fields"):
            other = getattr(a, name, None)
            if getattr(other, "_fields", None) != cls._fields:
                return name
    return None


def _convert(value, K):
    """``value`` with every named tuple (``Setting``, ``Lane``, ``Work`` ...) rebuilt as the
    class of the same name of kernel module ``K`` (the same fields: :func:`_differing_argument`)."""
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        return getattr(K, type(value).__name__)(*(_convert(v, K) for v in value))
    return value


def _widened(setting, K):
    """``setting`` (of BEFORE's package) with its parameter arrays P and I as long as kernel
    module ``K``'s (``N_P``, ``N_I``): fields that K has and BEFORE has not are 0
    (``I_CHILD_PLAIN``'s default, for one), not memory read past the array's end, but for
    those that run.kernel_params sets from this process or the retina: K's
    ``pcg64_address()`` (``I_PCG64``) and the retina's columns (``I_RETINA_COLUMNS``)."""
    import numpy as np

    def wide(a, n):
        return a if len(a) >= n else np.concatenate([a, np.zeros(n - len(a), dtype=a.dtype)])

    known = len(setting.I)
    out = setting._replace(P=wide(setting.P, K.N_P), I=wide(setting.I, K.N_I))
    if getattr(K, "I_PCG64", -1) >= known:
        out.I[K.I_PCG64] = ctypes.c_int64(K.pcg64_address()).value  # (K's own function)
    if getattr(K, "I_RETINA_COLUMNS", -1) >= known:  # (the points of the first row)
        ahead = setting.ahead
        out.I[K.I_RETINA_COLUMNS] = int(np.argmax(ahead != ahead[0])) or len(ahead)
    return out


def _alternate(after: Path, rounds: int, preset: str, sets: list[str]) -> dict:
    """The lives of ``--in-process``, in this process (BEFORE's package on the path;
    ``after``: :func:`private_copy` of AFTER's kernel module)."""
    import time

    from evoimrl.bench import bench_steps
    from evoimrl.config import load_config
    from evoimrl.genomes import handcoded_genome
    from evoimrl.lifetime import kernels as KB
    from evoimrl.lifetime.run import _prepare, _setting
    from evoimrl.world.world import build_world

    KA = _kernels_module(after, "evoimrl_after_kernels")  # (a private copy of the file)
    cfg = load_config(preset, overrides=(*bench_steps(), *sets))
    world = build_world(cfg.world, cfg.robot)
    genome = handcoded_genome(cfg)
    nc = cfg.experts.n_experts + cfg.selector.sub_selectors
    tag = KB.experts_tag(nc)
    steps = cfg.childhood_steps + len(world.tasks) * cfg.lifetime.adulthood_steps_per_task
    kernels = {"before": KB, "after": KA}

    def life(K, seed: int) -> tuple[float, list]:
        lane = _prepare(cfg, world, genome, seed, 0, None)
        setting = _setting(cfg, world, 0)
        if K is KA:
            lane = _convert(lane, KA)._replace(work=KA.workspace(nc, cfg.robot.n_inputs + 1))
            setting = _convert(_widened(setting, KA), KA)
        t = time.perf_counter()
        K.lifetime_kernel(setting, lane, tag)
        ns = (time.perf_counter() - t) / steps * 1e9
        return ns, [lane.successes.tolist(), lane.SU.tolist(), lane.su.tolist()]

    for K in kernels.values():  # compile or load
        life(K, 0)
    ns: dict[str, list[float]] = {"before": [], "after": []}
    same = True
    for r in range(rounds):
        lives = {}
        for key in (("before", "after") if r % 2 == 0 else ("after", "before")):
            t, lives[key] = life(kernels[key], 1000 + r)
            ns[key].append(round(t, 1))
        same = same and lives["before"] == lives["after"]
    ratios = [round(a / b, 3) for a, b in zip(ns["after"], ns["before"], strict=True)]
    return {"ns_per_step": ns, "after_over_before_per_life": ratios,
            "after_over_before_median": statistics.median(ratios), "same_lives": same}


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("before", help="git revision or checkout directory")
    p.add_argument("after", help="git revision or checkout directory")
    p.add_argument("--rounds", type=positive, default=3, help="alternating rounds (default 3)")
    p.add_argument("--preset", default="paper", help="bench preset (default paper)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override passed to evoimrl bench (repeatable)")
    p.add_argument("--in-process", action="store_true",
                   help="both kernels in one process, alternating life by life")
    p.add_argument("--out", help="also write the JSON object to this file")
    for side in ("before", "after"):
        p.add_argument(f"--env-{side}", action="append", default=[], metavar="NAME=VALUE",
                       help=f"environment variable for {side.upper()}'s processes only "
                            "(repeatable)")
    p.add_argument("--lives", help=argparse.SUPPRESS)  # (--in-process: private_copy(AFTER))
    args = p.parse_args(argv)
    envs = {side: _environment(getattr(args, f"env_{side}"), f"--env-{side}")
            for side in ("before", "after")}
    if args.in_process and (envs["before"] or envs["after"]):
        refuse("--env-before/--env-after: not with --in-process (one process for both)")
    same_dir = (Path(args.before).is_dir() and Path(args.after).is_dir()
                and Path(args.before).resolve() == Path(args.after).resolve())
    if same_dir and _numba_options_share_a_cache(envs["before"], envs["after"]):
        refuse("--env-before/--env-after: one checkout as both sides shares one numba cache, "
               "whose index ignores code-generation options: give one side a NUMBA_CACHE_DIR "
               "of its own (its kernel compiled there in that environment)")
    if args.lives:  # (the two kernels' arguments were compared by the calling process)
        print(json.dumps(_alternate(Path(args.lives), args.rounds, args.preset, args.set)))
        return 0
    for name, ref in (("before", args.before), ("after", args.after)):
        if Path(ref).is_dir():
            if not (Path(ref) / "src" / "evoimrl").is_dir():
                refuse(f"{name}: {ref} is a directory but not a checkout (no src/evoimrl)")
        elif _revision(ref) is None:
            refuse(f"{name}: {ref!r} is neither a checkout directory nor a revision of "
                    f"this repository")
    # the bench lifetime's configuration, before any checkout or compile: as BEFORE's checkout
    # reads it when BEFORE is a directory, else as this checkout does (a revision's own
    # evoimrl bench checks it again)
    src = Path(args.before).resolve() / "src" if Path(args.before).is_dir() else ROOT / "src"
    why = _config_refusal(src, args.preset, args.set)
    if why:
        refuse(f"--preset/--set: {why}")
    extra = ["--preset", args.preset] + [a for s in args.set for a in ("--set", s)]
    signal.signal(signal.SIGTERM, _terminated)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            srcs = [_source(args.before, Path(tmp), "before", env_extra=envs["before"]),
                    # (--in-process compiles AFTER's kernel in its own process)
                    _source(args.after, Path(tmp), "after", compile=not args.in_process,
                            env_extra=envs["after"])]
            if args.in_process:
                return emit(_in_process(srcs, args), args.out)
            runs: dict[str, list[dict]] = {"before": [], "after": []}
            for i in range(args.rounds):
                for key, (src, label) in zip(("before", "after"), srcs, strict=True):
                    runs[key].append(_bench(src, label, extra, envs[key]))
                print(f"round {i + 1}: before {runs['before'][-1]['ns_per_step']:.1f}, "
                      f"after {runs['after'][-1]['ns_per_step']:.1f} ns per step",
                      file=sys.stderr)
        finally:
            for name in ("before", "after"):
                if (Path(tmp) / name).exists():
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                    str(Path(tmp) / name)], check=False, capture_output=True)
    result: dict = {"command": "python benchmarks/kernel_ab.py " + " ".join(sys.argv[1:]),
                    "preset": args.preset, "set": args.set, "rounds": args.rounds,
                    "machine": cpu(),
                    "cpus": os.cpu_count()}
    for key, (_, label) in zip(("before", "after"), srcs, strict=True):
        ns = [round(r["ns_per_step"], 1) for r in runs[key]]
        single = [round(r["ns_per_step_single"], 1) for r in runs[key]]
        result[key] = {"version": label, "environment": envs[key], "ns_per_step": ns,
                       "ns_per_step_single": single,
                       "ns_per_step_median": statistics.median(ns),
                       "ns_per_step_single_median": statistics.median(single),
                       "batch": runs[key][0]["batch"]}
    result["after_over_before"] = round(result["after"]["ns_per_step_median"]
                                        / result["before"]["ns_per_step_median"], 3)
    return emit(result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
