"""Shared fixtures: one reduced problem and its first verified solve, built once per session."""
import pytest

from pipeline.compose import compose
from pipeline.nlp import build_problem
from pipeline.solve import build_solver, solve

SMALL = ["nodes=[7,7,7,3]", "solver.polish=false"]  # a reduced stage 1 (no polish)


@pytest.fixture(scope="session")
def small():
    """(config, problem, solver) of the reduced flat-ground problem."""
    cfg = compose(SMALL)
    prob = build_problem(cfg)
    return cfg, prob, build_solver(prob, cfg.solver)


@pytest.fixture(scope="session")
def first_verified(small):
    """The first of seeds 0-5 that converges and verifies, and the results before it."""
    cfg, prob, solver = small
    tried = []
    for seed in range(6):
        res = solve(cfg, seed=seed, prob=prob, solver=solver)
        tried.append(res)
        if res.verified:
            return res, tried[:-1]
    pytest.fail("no verified solve among seeds 0-5: "
                + str([(r.seed, r.status, r.failed_checks) for r in tried]))


@pytest.fixture(scope="module")
def stored_run(tmp_path_factory, first_verified):
    """A real run folder holding the first verified reduced-size solve (one per test module).

    Returns (run folder, result, config)."""
    from pipeline import store
    from pipeline.run import provenance

    res, _ = first_verified
    cfg = compose(SMALL)
    run = tmp_path_factory.mktemp("stored_run")
    store.write_result(run, res, provenance(cfg), cfg)
    return run, res, cfg
