"""A real Dask cluster on loopback (a scheduler and two worker processes) gives the same run as
the local process pool, also when a worker is killed in the middle of a generation."""

import json
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from evoimrl.config import load_config
from evoimrl.evolution.executors import dask_executor, local_executor
from evoimrl.evolution.rundir import RunDir
from evoimrl.evolution.runner import evolve
from test_evolve import same_results

pytest.importorskip("distributed")
DASK = shutil.which("dask", path=str(__import__("pathlib").Path(sys.executable).parent))

# lifetimes long enough (~0.1 s) that a worker can be killed while jobs are in flight
OVERRIDES = ["lifetime.adulthood_steps_per_task=20000", "lifetime.fitness_window=5000",
             "lifetime.curve_bin=5000"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    if DASK is None:
        pytest.skip("the dask command is not installed beside this Python")
    sf = tmp_path_factory.mktemp("dask") / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    sched = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                              "--no-dashboard", "--scheduler-file", str(sf)], **quiet)
    deadline = time.time() + 60
    while not sf.exists() and time.time() < deadline:
        time.sleep(0.1)
    time.sleep(0.2)
    address = json.loads(sf.read_text())["address"]
    workers = [subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--no-nanny",
                                 "--no-dashboard", "--host", "127.0.0.1"], **quiet)
               for _ in range(2)]
    yield address, workers
    for p in [*workers, sched]:
        p.kill()
        p.wait()


@pytest.fixture(scope="module")
def pool_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pool") / "run"
    ex = local_executor(2)
    try:
        evolve(load_config("smoke", overrides=OVERRIDES), RunDir(out), 11, ex, quiet=True)
    finally:
        ex.shutdown()
    return out


def _wait_for_workers(client, n):
    client.wait_for_workers(n, timeout=60)


def test_dask_cluster_gives_the_process_pool_result(cluster, pool_run, tmp_path):
    address, _ = cluster
    ex, client = dask_executor(address)
    try:
        _wait_for_workers(client, 2)
        evolve(load_config("smoke", overrides=OVERRIDES), RunDir(tmp_path / "run"), 11, ex,
               quiet=True)
    finally:
        client.close()
    same_results(pool_run, tmp_path / "run")


def test_killing_a_worker_mid_generation_changes_nothing(cluster, pool_run, tmp_path):
    from evoimrl.evolution.evaluate import make_jobs

    address, workers = cluster
    ex, client = dask_executor(address)
    n = load_config("smoke").evolution.population
    jobs = len(make_jobs(1, "", np.zeros((n, 1, 1)), np.arange(n)))  # of generation 1

    class KillsAWorker:
        """Forwards to the Dask executor; kills worker 0 once generation 1 is submitted."""

        killed = False
        submitted = 0

        def submit(self, fn, job):
            f = ex.submit(fn, job)
            if job.generation == 1:
                KillsAWorker.submitted += 1
                if KillsAWorker.submitted == jobs and not KillsAWorker.killed:
                    workers[0].kill()
                    KillsAWorker.killed = True
            return f

    try:
        _wait_for_workers(client, 1)
        evolve(load_config("smoke", overrides=OVERRIDES), RunDir(tmp_path / "run"), 11,
               KillsAWorker(), quiet=True)
    finally:
        client.close()
    assert KillsAWorker.killed and workers[0].wait(timeout=10) != 0
    same_results(pool_run, tmp_path / "run")


def test_cli_runs_on_the_cluster(cluster, pool_run, tmp_path):
    address, _ = cluster
    sets = [a for o in OVERRIDES for a in ("--set", o)]
    r = subprocess.run([sys.executable, "-m", "evoimrl.cli", "evolve", "--preset", "smoke",
                        "--seed", "11", "--out", str(tmp_path / "run"), "--scheduler", address,
                        "--quiet", *sets], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    same_results(pool_run, tmp_path / "run")


def test_a_study_on_the_cluster_gives_the_inline_study(cluster, tmp_path):
    """Every kind of studies/smoke.toml (GA runs, baselines, held-out lifetimes) gives the
    same files on the Dask cluster as in-process."""
    from evoimrl.evolution.evaluate import InlineExecutor
    from evoimrl.studies.run import run_study
    from evoimrl.studies.spec import load_study
    from test_study import SMOKE, rows

    address, _ = cluster
    run_study(load_study(SMOKE), tmp_path / "inline", InlineExecutor(), quiet=True)
    ex, client = dask_executor(address)
    try:  # (an earlier test of this module kills one of the two workers)
        _wait_for_workers(client, 1)
        run_study(load_study(SMOKE), tmp_path / "dask", ex, quiet=True)
    finally:
        client.close()
    for name in ("runs.csv", "heldout.csv", "generations.csv", "summary.csv", "tests.csv"):
        assert rows(tmp_path / "dask" / name) == rows(tmp_path / "inline" / name), name
