"""The README's dask instructions as a new user follows them, with real processes.

``dask scheduler`` and ``dask worker`` are started as command-line programs from the venv's
``bin/``, in a folder outside the repository and without PYTHONPATH (or with tests/faults/
only, which holds no project code: a seed that segfaults), so they import the project only if
``make install`` installed it; ``python -m pipeline.run`` runs as a subprocess. A cluster
that cannot run the tasks (a worker or scheduler environment without the project, no worker
at all) must fail within seconds with one clear message, exit code 2.
"""
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline import store

from presets import SMALL

ROOT = Path(__file__).resolve().parent.parent
DASK = Path(sys.executable).parent / "dask"
# stage 1 only: the cluster's mechanics with verified gaits (the polish: tests/test_objective.py)
SWEEP = ["experiment=smoke", "sweep.seeds=2", "sweep.terrains=[flat]", *SMALL]
# an environment without this project: a meta-path finder that refuses to import `pipeline`
REFUSE = '''
import sys


class _NoPipeline:
    def find_spec(self, name, path=None, target=None):
        if name == "pipeline" or name.startswith("pipeline."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, _NoPipeline())
'''

pytestmark = [pytest.mark.skipif(not DASK.exists(), reason="no dask command in the venv"),
              pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _clean_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return {**env, "OMP_NUM_THREADS": "1", **extra}


def _group(pgid: int) -> set:
    """Pids of a process group (a `dask worker` and the worker processes its nanny spawns)."""
    pids = set()
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if os.getpgid(int(p.name)) == pgid:
                    pids.add(int(p.name))
            except (ProcessLookupError, PermissionError):
                pass
    return pids


class Cluster:
    """Scheduler and workers as CLI subprocesses in ``tmp_path``, killed at the end."""

    def __init__(self, tmp_path: Path):
        self.dir = tmp_path / "cluster"
        self.dir.mkdir()
        self.procs = []
        self.address = None

    def _start(self, name, args, env):
        log = open(self.dir / f"{name}.log", "w")
        proc = subprocess.Popen([str(DASK), *args], cwd=self.dir, env=env, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(proc)
        return proc

    def scheduler(self, env=None) -> str:
        port = _free_port()
        self._start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"], env or _clean_env())
        deadline = time.time() + 30
        while time.time() < deadline:  # listening
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    self.address = f"tcp://127.0.0.1:{port}"
                    return self.address
            time.sleep(0.1)
        pytest.fail("the dask scheduler did not start: " + self.log("scheduler"))

    def worker(self, env=None):
        return self._start("worker", ["worker", self.address, "--nthreads", "1", "--nworkers",
                                      "1", "--no-dashboard", "--local-directory",
                                      str(self.dir)], env or _clean_env())

    def log(self, name) -> str:
        return (self.dir / f"{name}.log").read_text()[-3000:]

    def stop(self):
        for proc in reversed(self.procs):
            with_kill = [signal.SIGTERM, signal.SIGKILL]
            for sig in with_kill:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    proc.wait(timeout=5)
                    break
                except subprocess.TimeoutExpired:
                    continue


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    yield c
    c.stop()


def _refusing_env(tmp_path: Path) -> dict:
    site = tmp_path / "no_pipeline"
    site.mkdir()
    (site / "sitecustomize.py").write_text(REFUSE)
    return _clean_env(PYTHONPATH=str(site))


def _sweep(cluster, runs: Path, *args, timeout=240, env=None):
    """``python -m pipeline.run`` from the repository, as the README says (``env``: default
    ``_clean_env()``)."""
    t0 = time.time()
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.run", *SWEEP, "sweep.backend=dask",
                             f"sweep.dask_address={cluster.address}", f"paths.runs={runs}",
                             *args], cwd=ROOT, env=env or _clean_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"the sweep hung:\n{err[-2000:]}\nworker: {cluster.log('worker')}")
    return proc, out, err, time.time() - t0


def test_a_sweep_on_a_cli_cluster_started_outside_the_repository(tmp_path, cluster):
    cluster.scheduler()
    worker = cluster.worker()
    proc, out, err, _ = _sweep(cluster, tmp_path / "runs", "sweep.name=cli")
    assert proc.returncode == 0, err[-3000:] + "\nworker log:\n" + cluster.log("worker")
    recs = store.load_records(tmp_path / "runs" / "cli")
    assert sorted(recs["seed"]) == [0, 1]
    assert recs["verified"].all(), recs[["seed", "status", "verified"]]
    valid, corrupt = store.scan(tmp_path / "runs" / "cli")
    assert corrupt == [] and len(valid) == 2
    # solved by the dask worker's processes, not by the runner
    pids = {int(p) for p in recs["worker_pid"]}
    assert proc.pid not in pids
    assert pids <= _group(worker.pid), (pids, _group(worker.pid))
    assert "solved    2" in out


def test_a_seed_that_kills_its_dask_worker_becomes_a_record(tmp_path, cluster, faults_env):
    """A task that kills its dask worker ends in KilledWorker: the seed is isolated, stored."""
    # no retry instead of dask's default three: the same path, three worker restarts fewer
    cluster.scheduler(env=_clean_env(DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0"))
    # seed 1 segfaults wherever it runs: on the dask worker, then in the runner's own loky
    # process that re-runs it alone (backends.isolated); PYTHONPATH is tests/faults/ only
    crash = faults_env(_clean_env(), crash=[1])
    cluster.worker(env=crash)
    proc, out, err, _ = _sweep(cluster, tmp_path / "runs", "sweep.name=crash", "sweep.seeds=3",
                               env=crash)
    assert proc.returncode == 0, err[-3000:]
    recs = store.load_records(tmp_path / "runs" / "crash").set_index("seed")
    assert sorted(recs.index) == [0, 1, 2]
    assert recs.loc[1, "status"] == "crashed"
    assert recs.loc[[0, 2], "verified"].all()
    assert "crashed/timeout 1" in out


@pytest.mark.parametrize("broken", ["worker", "scheduler"])
def test_a_cluster_that_cannot_import_the_project_fails_fast(tmp_path, cluster, broken):
    bad = _refusing_env(tmp_path)
    cluster.scheduler(env=bad if broken == "scheduler" else None)
    cluster.worker(env=bad if broken == "worker" else None)
    proc, out, err, wall = _sweep(cluster, tmp_path / "runs", "sweep.name=bad",
                                  "sweep.dask_timeout_s=20", timeout=90)
    assert proc.returncode == 2, err[-3000:]
    assert wall < 30
    last = err.strip().splitlines()[-1]
    assert last.startswith("configuration error: sweep.backend=dask"), err[-3000:]
    assert "cannot import 'pipeline' (ModuleNotFoundError" in last
    assert ("the scheduler tcp://" if broken == "scheduler" else "worker tcp://") in last
    assert "make install" in last and "PYTHONPATH" in last
    assert "Traceback" not in err
    assert not list(tmp_path.rglob("*.parquet"))


def test_no_worker_fails_fast(tmp_path, cluster):
    cluster.scheduler()
    proc, out, err, wall = _sweep(cluster, tmp_path / "runs", "sweep.name=none",
                                  "sweep.dask_timeout_s=2", timeout=90)
    assert proc.returncode == 2, err[-3000:]
    assert wall < 30
    assert "no dask worker connected within sweep.dask_timeout_s=2 s" in err
    assert f"dask worker {cluster.address}" in err
    assert not list(tmp_path.rglob("*.parquet"))


def test_no_scheduler_fails_fast(tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    out = subprocess.run([sys.executable, "-m", "pipeline.run", *SWEEP, "sweep.backend=dask",
                          f"sweep.dask_address={address}", "sweep.dask_timeout_s=2",
                          f"paths.runs={tmp_path}"], cwd=ROOT, env=_clean_env(),
                         capture_output=True, text=True, timeout=90)
    assert out.returncode == 2, out.stderr[-3000:]
    assert f"cannot connect to a dask scheduler at {address}" in out.stderr
    assert "Traceback" not in out.stderr
