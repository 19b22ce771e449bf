"""The memory of a command's processes while it runs: each process's peak, read every second.

    python benchmarks/pool_memory.py [--every SECONDS] [--out FILE.json] -- COMMAND [ARG ...]

Runs COMMAND (everything after ``--``; e.g. ``make run``, or ``evoimrl evolve --preset paper
--out runs/paper``) and, while it runs, reads every ``--every`` seconds (default 1)
``/proc/PID/status`` and ``/proc/PID/smaps_rollup`` of it and of every process under it. Per
process: its role (a pool ``worker``, the pool's ``resource_tracker``, else the program's
name), its command line and the largest value read of VmHWM (the kernel's own peak of the
resident set, so a peak between two readings counts), RssAnon and RssFile (the resident
set's anonymous and file-backed parts) and Pss (the resident set with each page shared by k
processes counted as 1/k; its anonymous and file-backed parts); a process that execs another
program gets a row for each. All in MiB (kB / 1024). A library's pages that several workers
map count whole in each one's VmHWM and RssFile and once in all their Pss together; what a
process reached after its last reading (VmHWM aside) is not seen. Also the command's wall
time and exit code (the script's is 1 when the command's is not 0); the JSON is written when
it ends. Linux only.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path

from _emit import Parser, cpu, emit, proc_kb, refuse, summary, writable_out  # benchmarks/_emit.py

FIELDS = ("VmHWM", "RssAnon", "RssFile", "Pss", "Pss_Anon", "Pss_File")  # (status, smaps_rollup)


def _children() -> dict[int, list[int]]:
    """Every process's children, from /proc/*/stat."""
    kids: dict[int, list[int]] = {}
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            stat = (p / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])  # (the name in brackets may hold spaces)
        kids.setdefault(ppid, []).append(int(p.name))
    return kids


def _tree(root: int) -> list[int]:
    kids, out, todo = _children(), [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo.extend(kids.get(pid, []))
    return out


def _role(cmdline: str) -> str:
    if "resource_tracker" in cmdline:
        return "resource_tracker"
    if "multiprocessing" in cmdline:  # a spawned pool worker's command line
        return "worker"
    return Path(cmdline.split(" ", 1)[0]).name or "?"


def _read(pid: int) -> tuple[str, dict[str, int]] | None:
    base = Path("/proc") / str(pid)
    try:
        cmdline = (base / "cmdline").read_bytes().replace(b"\0", b" ").decode().strip()
        values = {**proc_kb((base / "status").read_text()),
                  **proc_kb((base / "smaps_rollup").read_text())}
    except (OSError, ValueError):  # (gone, or not ours to read)
        return None
    return cmdline, {k: values.get(k, 0) for k in FIELDS}


def _every(text: str) -> float:
    """``--every``: seconds in [0.05, 3600] (more often, the readings take a core)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.05 <= value <= 3600:
        raise argparse.ArgumentTypeError(f"must be a number of seconds in [0.05, 3600], "
                                         f"got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=summary(__doc__))
    p.add_argument("--every", type=_every, default=1.0,
                   help="seconds between readings, in [0.05, 3600] (default 1)")
    p.add_argument("--out", default=None, help="also write the JSON here")
    p.add_argument("command", nargs="+", help="the command to run, after -- (e.g. -- make run)")
    args, unknown = p.parse_known_args(argv)
    if unknown:
        refuse(f"unrecognized arguments: {' '.join(unknown)} (put the command after --, "
               f"e.g. -- make -j2 run)")
    if args.out is not None:
        writable_out(args.out)
    if not Path("/proc/self/smaps_rollup").exists():
        refuse("needs Linux's /proc/PID/smaps_rollup")
    start = time.perf_counter()
    try:
        child = subprocess.Popen(args.command)
    except OSError as e:
        refuse(f"command: cannot run {args.command[0]!r}: {e.strerror}")
    # a row per process and program: a process that execs another program starts a new row
    peaks: dict[tuple[int, str], dict] = {}
    interrupted = False
    try:
        while True:
            done = child.poll() is not None
            for pid in _tree(child.pid):
                got = _read(pid)
                if got is None:
                    continue
                cmdline, values = got
                row = peaks.setdefault((pid, cmdline), {k: 0 for k in FIELDS})
                for k, v in values.items():
                    row[k] = max(row[k], v)
            if done:
                break
            time.sleep(args.every)
    except KeyboardInterrupt:  # (the command had the interrupt too): what was read is kept
        interrupted = True
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # (a second one while the command ends)
        child.wait()
    wall = time.perf_counter() - start
    processes = [{"pid": pid, "role": _role(cmdline), "cmdline": cmdline[:300],
                  **{k: round(r[k] / 1024, 1) for k in FIELDS}}
                 for (pid, cmdline), r in sorted(peaks.items())]
    result = {"command": "python benchmarks/pool_memory.py " + " ".join(sys.argv[1:]),
              "cpu": cpu(), "unit": "MiB", "every_s": args.every, "wall_s": round(wall, 1),
              "exit_code": child.returncode, "interrupted": interrupted,
              "processes": processes,
              "workers_vmhwm": [r["VmHWM"] for r in processes if r["role"] == "worker"]}
    emit(result, args.out)
    return 0 if child.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
