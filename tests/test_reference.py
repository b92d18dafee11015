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

from presets import DEFAULT_SMALL

REFERENCE = Path(__file__).resolve().parent / "reference" / "default_method.json"
OVERRIDES = [*DEFAULT_SMALL, "terrain=flat", "seed=0"]
EXACT = ("status", "verified", "polish_status", "method")
ITERATIONS = 3
COT_REL = 1e-6


def _observed() -> dict:
    res = solve(compose(OVERRIDES))
    return {"overrides": OVERRIDES, "status": res.status, "verified": res.verified,
            "polish_status": res.polish_status, "method": res.method,
            "stage1_iterations": res.stage1_iterations,
            "polish_iterations": res.polish_iterations, "stage1_cot": res.stage1_cot,
            "cot": res.cot, "cot_integrated": res.cot_integrated}


@pytest.fixture(scope="module")
def observed():
    got = _observed()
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
