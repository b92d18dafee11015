"""Solves that several test modules need, made once per test session (plain helpers; pytest
puts tests/ on sys.path).

`make test` runs two xdist workers, and a module's fixture runs in whichever worker got
the module: without sharing, the default method's seed-0 solve at [7,7,7,3] ran in four
modules (about 22 s each). :func:`shared_solve` keeps each (overrides, seed) result in the
session's common temporary folder; a file lock makes a second worker wait for the first
worker's solve instead of repeating it.
"""
import fcntl
import hashlib
import json
import os
import pickle
from pathlib import Path

from pipeline.compose import compose
from pipeline.solve import SolveResult, solve


def session_folder(tmp_path_factory) -> Path:
    """A folder every xdist worker of this session shares (their base folders' parent)."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / "shared-solves"
    folder.mkdir(exist_ok=True)
    return folder


def shared_solve(tmp_path_factory, overrides, seed: int) -> SolveResult:
    """``solve(compose(overrides), seed)``, solved once per session (by whichever worker
    asks first) and read back by every later caller."""
    return _shared(tmp_path_factory, overrides, seed)["result"]


def shared_report(tmp_path_factory, overrides, seed: int):
    """The same solve and the arguments of the active-bound report of its kept stage:
    (result, x, lam_x, lam_g, tol, node count of the kept stage's problem)."""
    d = _shared(tmp_path_factory, overrides, seed)
    return (d["result"], *d["report"])


def _shared(tmp_path_factory, overrides, seed: int) -> dict:
    key = hashlib.sha1(json.dumps([list(overrides), seed]).encode()).hexdigest()[:16]
    path = session_folder(tmp_path_factory) / f"{key}.pickle"
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            return pickle.loads(path.read_bytes())
        res, kept = solve_and_report(overrides, seed)
        report = None if kept is None else (*kept[1:], kept[0].n_nodes)
        tmp = path.with_suffix(".part")
        tmp.write_bytes(pickle.dumps({"result": res, "report": report}))
        tmp.replace(path)
        return {"result": res, "report": report}


def solve_and_report(overrides, seed: int):
    """The solve, recording every active-bound report's arguments: (result, the kept
    stage's (problem, x, lam_x, lam_g, tol)), the kept call being the one whose solution is
    the stored trajectory (the polish, or stage 1 where the polish was rejected; None if
    no trajectory)."""
    import numpy as np
    import pytest

    import pipeline.solve

    calls, real = [], pipeline.solve.active_labels

    def record(prob, x, lam_x, lam_g, tol):
        calls.append((prob, np.array(x), np.array(lam_x), np.array(lam_g), tol))
        return real(prob, x, lam_x, lam_g, tol)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pipeline.solve, "active_labels", record)
        res = solve(compose(list(overrides)), seed=seed)
    u = None if res.trajectory is None else res.trajectory["u"]
    kept = [c for c in calls if u is not None and c[0].n_nodes == u.shape[0]
            and np.allclose(c[0].unpack(c[1])["u"], u)]
    return res, (kept[-1] if kept else None)
