"""Where the sweep's solves run: loky processes, a dask.distributed cluster, or in-process.

``sweep.backend`` selects one of

* ``loky`` (default): joblib's worker processes on this machine, with a watchdog
  (:func:`solve_time_limit`); ``sweep.n_jobs=1`` still runs each solve
  in a separate process (:func:`isolated`), so a crashing solve never takes the runner down.
* ``dask``: one future per seed on the cluster at ``sweep.dask_address``. Before anything
  is submitted, :func:`dask_client` checks that the scheduler and every worker can import
  this project at the client's version and commit, with the same package versions, and
  fails within ``sweep.dask_timeout_s`` naming the cause (:class:`ConfigError`, exit code 2):
  a cluster that cannot run the tasks otherwise hangs or fails deep inside dask.
* ``sequential``: every solve in this process (debugging; no crash isolation).
"""
from __future__ import annotations

import contextlib
import multiprocessing
import uuid
from typing import Callable, Dict, Iterable, Iterator, List, Sequence

from pipeline.config import Config, ConfigError

_FIX = ("install the project into that environment (make install) or put the checkout on "
        "its PYTHONPATH")


# ------------------------------------------------------------------------- failures
def is_worker_failure(exc: BaseException) -> bool:
    """A worker process died or hung (as opposed to an error in our own code)."""
    from concurrent.futures.process import BrokenProcessPool

    from joblib.externals.loky.process_executor import TerminatedWorkerError

    if isinstance(exc, (TerminatedWorkerError, BrokenProcessPool)) or is_timeout(exc):
        return True
    return type(exc).__name__ in ("KilledWorker", "CommClosedError")  # dask.distributed


def is_timeout(exc: BaseException) -> bool:
    """A watchdog timeout (joblib raises multiprocessing's TimeoutError, futures the builtin)."""
    return isinstance(exc, (TimeoutError, multiprocessing.TimeoutError))


def solve_time_limit(cfg: Config) -> float:
    """Seconds a solve may take before the watchdog kills it: each stage's
    ``solver.max_wall_time`` (``method.stages``), plus ``sweep.watchdog_s``.

    IPOPT's own limit holds per stage, so a solve whose stage 1 is slow may still polish.
    """
    from pipeline.method import resolve_stage

    stages = range(len(cfg.method.stages))
    limits = [resolve_stage(cfg, i).cfg.solver.max_wall_time for i in stages]
    return sum(limits) + cfg.sweep.watchdog_s


# ------------------------------------------------------------------------- loky, sequential
def isolated(task: Callable, cfg: Config, seed: int, *args) -> Dict:
    """``task(cfg, seed, *args)`` alone in a fresh worker process (raises if that process dies)."""
    from joblib.externals.loky import get_reusable_executor

    executor = get_reusable_executor(max_workers=1, kill_workers=True)
    future = executor.submit(task, cfg, seed, *args)
    try:
        return future.result(timeout=solve_time_limit(cfg))
    except TimeoutError:
        executor.shutdown(wait=False, kill_workers=True)  # the watchdog: kill the hung solve
        raise


def run_tasks(task: Callable, cfg: Config, seeds: Sequence[int], *args,
              client=None) -> Iterable[Dict]:
    """``task(cfg, seed, *args)`` for every seed on ``cfg.sweep.backend``, in finishing order."""
    from joblib import Parallel, delayed

    s = cfg.sweep
    if s.backend == "dask":
        return _dask_results(client, task, cfg, seeds, *args)
    if s.backend == "loky" and s.n_jobs == 1:
        # joblib would run n_jobs=1 in this process: keep the worker apart instead
        return (isolated(task, cfg, k, *args) for k in seeds)
    if s.backend == "sequential":
        parallel = Parallel(n_jobs=1, backend="sequential", return_as="generator_unordered")
    else:
        parallel = Parallel(n_jobs=s.n_jobs, backend="loky", return_as="generator_unordered",
                            timeout=solve_time_limit(cfg),
                            inner_max_num_threads=1)
    return parallel(delayed(task)(cfg, k, *args) for k in seeds)


# ------------------------------------------------------------------------- dask
def _dask_results(client, task: Callable, cfg: Config, seeds: Sequence[int],
                  *args) -> Iterator[Dict]:
    # One future per seed, not joblib's dask backend: joblib runs everything in the client
    # process when the cluster has a single worker thread (its effective n_jobs is then 1).
    from dask.distributed import as_completed

    # a fresh key per submission: a seed re-submitted after a worker failure must not get
    # the failed task's result back from the scheduler
    token = uuid.uuid4().hex[:8]
    futures = [client.submit(task, cfg, k, *args, pure=False,
                             key=f"solve-{cfg.terrain.name}-seed{k}-{token}") for k in seeds]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.cancel([f for f in futures if not f.done()])


def _probe_function():
    """What :func:`check_cluster` runs on the scheduler and each worker.

    Defined inside a function so that cloudpickle ships it by value: a worker that cannot
    import ``pipeline`` can still run it and report why.
    """
    def probe(dask_scheduler=None, dask_worker=None):
        import importlib

        try:
            prov = importlib.import_module("pipeline.provenance")
            importlib.import_module("pipeline.run")  # the task's module and all it imports
        except BaseException as exc:  # noqa: BLE001 - reported, not handled
            return {"error": f"{type(exc).__name__}: {exc}", "kind": type(exc).__name__}
        return {"root": str(prov.ROOT), "version": prov.package_version(),
                "commit": prov.git_commit(), "versions": prov.versions()}

    return probe


def _mismatch(where: str, got: Dict, want: Dict, imports_only: bool = False) -> List[str]:
    """Messages for one process whose probe result differs from this client's."""
    if "error" in got:
        return [f"{where} cannot import 'pipeline' ({got['error']}); {_FIX}"]
    if imports_only:
        return []
    out = []
    for key, label in (("version", "project version"), ("commit", "git commit")):
        if got[key] != want[key]:
            out.append(f"{where} runs pipeline from {got['root']} at {label} {got[key]}, this "
                       f"client {want[key]} (from {want['root']}); the records would name "
                       "the wrong code: update the workers' checkout (make install)")
    diff = [f"{k} {got['versions'].get(k)} vs {v}" for k, v in want["versions"].items()
            if got["versions"].get(k) != v]
    if diff:
        out.append(f"{where} has other package versions than this client ({', '.join(diff)}); "
                   "install the same lock there (make install)")
    return out


def check_cluster(client, cfg: Config) -> int:
    """Fail (ConfigError) unless the cluster can run this project's tasks; returns #workers.

    Checks, each within ``sweep.dask_timeout_s``: a worker is connected; the scheduler
    (which unpickles the task graph) imports ``pipeline``; every worker imports it at this
    client's project version and git commit, with the same casadi/numpy/pandas/pyarrow/python;
    dask's own ``Client.get_versions(check=True)`` (dask, distributed, cloudpickle, ...).
    """
    from pipeline.provenance import ROOT, git_commit, package_version, versions

    s = cfg.sweep
    head = f"sweep.backend=dask ({s.dask_address})"
    try:
        client.wait_for_workers(1, timeout=s.dask_timeout_s)
    except TimeoutError:
        raise ConfigError(
            f"{head}: no dask worker connected within sweep.dask_timeout_s={s.dask_timeout_s:g} "
            f"s; start workers with `dask worker {s.dask_address} --nthreads 1`") from None
    probe = _probe_function()
    try:
        scheduler = client.sync(client._run_on_scheduler, probe,
                                callback_timeout=s.dask_timeout_s)
        workers = client.sync(client._run, probe, on_error="return",
                              callback_timeout=s.dask_timeout_s)
    except TimeoutError:
        raise ConfigError(f"{head}: the scheduler or a worker did not answer the environment "
                          f"check within sweep.dask_timeout_s={s.dask_timeout_s:g} s") from None
    want = {"root": str(ROOT), "version": package_version(), "commit": git_commit(),
            "versions": versions()}
    # the scheduler unpickles the task graph (so it must import pipeline) but runs no solve
    problems = _mismatch(f"the scheduler {s.dask_address}", scheduler, want, imports_only=True)
    for addr, got in sorted(workers.items()):
        if isinstance(got, BaseException):
            got = {"error": f"{type(got).__name__}: {got}"}
        problems += _mismatch(f"worker {addr}", got, want)
    if problems:
        more = f" (and {len(problems) - 1} more problem(s))" if len(problems) > 1 else ""
        raise ConfigError(f"{head}: {problems[0]}{more}")
    try:
        client.get_versions(check=True)
    except ValueError as exc:
        raise ConfigError(f"{head}: dask reports different package versions between this "
                          f"client, the scheduler and the workers; {_FIX}:\n{exc}") from None
    return len(workers)


@contextlib.contextmanager
def dask_client(cfg: Config):
    """A checked ``dask.distributed.Client`` for ``sweep.backend=dask``, else ``None``."""
    if cfg.sweep.backend != "dask":
        yield None
        return
    from dask.distributed import Client

    s = cfg.sweep
    try:
        client = Client(s.dask_address, timeout=s.dask_timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"sweep.dask_address: cannot connect to a dask scheduler at "
                          f"{s.dask_address} within sweep.dask_timeout_s={s.dask_timeout_s:g} s"
                          f" ({type(exc).__name__}: {exc})") from None
    with client:
        check_cluster(client, cfg)
        yield client
