"""A pinned reference solve of the default method: any change of its behaviour is seen.

Flat ground, seed 0, the default method (explore, then polish at twice the intervals) and
formulation at the small mesh of ``presets.DEFAULT_SMALL``. The stored values are in
``tests/reference/default_method.json``. A change that is meant to alter them (a new
default, another formulation) updates the file on purpose, in the same commit, with::

    HTO_UPDATE_REFERENCE=1 .venv/bin/python -m pytest -p no:xdist tests/test_reference.py

and says in its message what moved and why. Tolerances: the statuses exactly; the
iterations of each stage within ``ITERATIONS`` (IPOPT's path is deterministic for one
machine and BLAS, measured identical over repeated runs; the slack is for another CPU's
rounding); the COTs within ``COT_REL`` (relative).
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from pipeline.compose import compose
from pipeline.solve import solve
from pipeline.store import StageCache

from presets import DEFAULT_SMALL

REFERENCE = Path(__file__).resolve().parent / "reference" / "default_method.json"
OVERRIDES = [*DEFAULT_SMALL, "terrain=flat", "seed=0"]
EXACT = ("status", "verified", "polish_status", "method")
ITERATIONS = 3
COT_REL = 1e-6


def _observed(res) -> dict:
    return {"overrides": OVERRIDES, "status": res.status, "verified": res.verified,
            "polish_status": res.polish_status, "method": res.method,
            "stage1_iterations": res.stage1_iterations,
            "polish_iterations": res.polish_iterations, "stage1_cot": res.stage1_cot,
            "cot": res.cot, "cot_integrated": res.cot_integrated}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The reference solve, its polish kept in a stage cache: (result, cache folder)."""
    folder = tmp_path_factory.mktemp("cache")
    return solve(compose(OVERRIDES), cache=StageCache(folder, "flat", 1e-8)), folder


@pytest.fixture(scope="module")
def observed(reference):
    got = _observed(reference[0])
    if os.environ.get("HTO_UPDATE_REFERENCE") == "1":
        REFERENCE.parent.mkdir(exist_ok=True)
        REFERENCE.write_text(json.dumps(got, indent=1) + "\n")
    return got


def test_the_default_method_reproduces_its_reference_solve(observed):
    ref = json.loads(REFERENCE.read_text())
    assert ref["overrides"] == OVERRIDES, "the reference was made with other overrides"
    for key in EXACT:
        assert observed[key] == ref[key], key
    for key in ("stage1_iterations", "polish_iterations"):
        assert abs(observed[key] - ref[key]) <= ITERATIONS, (key, observed[key], ref[key])
    for key in ("stage1_cot", "cot", "cot_integrated"):
        assert observed[key] == pytest.approx(ref[key], rel=COT_REL), key


def test_the_reference_is_a_verified_polished_gait(observed):
    """The pinned solve is worth pinning: both stages ran, the polish was kept, and the
    polish lowered the COT well below the regularised first stage's."""
    assert observed["verified"] and observed["polish_status"] == "polished"
    assert observed["polish_iterations"] > 0
    assert observed["cot"] < 0.7 * observed["stage1_cot"]
    assert abs(observed["cot_integrated"] - observed["cot"]) < 0.05 * observed["cot"]


def test_the_stage_cache_serves_the_reference_polish_unchanged(reference):
    """The same first stage again: no later stage runs, and the stored gait is the first
    solve's polished one, verified, naming where it came from (tests/test_stage_cache.py)."""
    import numpy as np

    own, folder = reference
    served = solve(compose(OVERRIDES), cache=StageCache(folder, "flat", 1e-8))
    assert own.polish_source == "" and own.polish_iterations > 0
    assert served.polish_status == own.polish_status == "polished"
    assert served.polish_source == "seed=0" and served.polish_iterations == 0
    assert served.polish_wall_s == 0.0 and served.iterations == served.stage1_iterations
    assert served.verified and served.cot == own.cot and served.stage1_cot == own.stage1_cot
    for k, v in own.trajectory.items():
        np.testing.assert_array_equal(served.trajectory[k], v, err_msg=k)
    assert served.record()["polish_source"] == "seed=0"
