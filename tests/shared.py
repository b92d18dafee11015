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
    key = hashlib.sha1(json.dumps([list(overrides), seed]).encode()).hexdigest()[:16]
    path = session_folder(tmp_path_factory) / f"{key}.pickle"
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            return pickle.loads(path.read_bytes())
        res = solve(compose(list(overrides)), seed=seed)
        tmp = path.with_suffix(".part")
        tmp.write_bytes(pickle.dumps(res))
        tmp.replace(path)
        return res
