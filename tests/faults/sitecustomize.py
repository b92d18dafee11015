"""Test-only faults for the sweep runner's subprocesses: a solve that crashes, one that hangs.

The crash isolation and the watchdog of :mod:`pipeline.run` are tested with real processes
(tests/test_run.py, tests/test_cluster.py), and the production code has no hook for it: a
test puts this folder on the ``PYTHONPATH`` of the processes it starts (the
``conftest.py`` fixture ``faults_env``), and Python imports ``sitecustomize`` at the
start-up of every interpreter, so the runner and each of its loky or dask worker processes
run this module (a dask test sets it for the runner too: the runner re-runs a seed whose
worker died alone in a local loky process). With

``HTO_TEST_CRASH_SEEDS=1,3``
    the solve of seeds 1 and 3 kills its own process with SIGSEGV (a segfaulting solver);
``HTO_TEST_HANG_SEEDS=2``
    the solve of seed 2 sleeps for good (a solver that never returns: the watchdog's case);

(comma-separated seeds) ``pipeline.solve.solve`` is wrapped as that module is imported; the
fault strikes in the worker after the problem is built, right before IPOPT would start.
Without either variable this module does nothing. It shadows any other ``sitecustomize``
of the interpreter (the project's venv has none). A fault that fails to strike fails the
tests (the seed is stored solved, not ``crashed`` / ``timeout``).
"""
import functools
import importlib.util
import os
import signal
import sys
import time

TARGET = "pipeline.solve"


def _seeds(var):
    """The seeds listed in environment variable ``var`` (comma-separated), as a set."""
    return {int(s) for s in os.environ.get(var, "").split(",") if s.strip()}


CRASH = _seeds("HTO_TEST_CRASH_SEEDS")
HANG = _seeds("HTO_TEST_HANG_SEEDS")


def faulty(solve):
    """``solve`` (:func:`pipeline.solve.solve`), except that the listed seeds crash or hang.

    Parameters
    ----------
    solve : callable
        The real ``solve(cfg, seed=None, ...)``.

    Returns
    -------
    callable
        A function with the same signature.
    """
    @functools.wraps(solve)
    def wrapped(cfg, seed=None, *args, **kwargs):
        chosen = cfg.seed if seed is None else seed
        if chosen in CRASH:
            os.kill(os.getpid(), signal.SIGSEGV)
        if chosen in HANG:
            time.sleep(1e6)
        return solve(cfg, seed, *args, **kwargs)

    return wrapped


class WrapOnImport:
    """A meta-path finder that wraps ``pipeline.solve.solve`` once that module is loaded.

    Lazily, not with an ``import pipeline.solve`` here: at start-up a loky worker has not
    yet received its parent's ``sys.path``, so an eager import could load another checkout's
    ``pipeline`` (an editable install), and every process would pay for CasADi's import.
    """

    def find_spec(self, name, path=None, target=None):
        if name != TARGET:
            return None
        sys.meta_path.remove(self)  # one module, once: find it as the import system would
        spec = importlib.util.find_spec(name)
        load = spec.loader.exec_module

        def exec_module(module):
            load(module)
            module.solve = faulty(module.solve)

        spec.loader.exec_module = exec_module
        return spec


if CRASH or HANG:
    sys.meta_path.insert(0, WrapOnImport())
