"""Shared fixtures: one reduced problem and its first verified solve, built once per session;
the environment of a subprocess whose solves of some seeds crash or hang (``faults_env``)."""
import os
from pathlib import Path

import pytest

from pipeline.compose import compose
from pipeline.nlp import build_problem
from pipeline.solve import build_solver, solve

from presets import SMALL

# `make test` runs `--dist loadfile`: xdist hands whole files to the two workers in collection
# order, so a long file collected last leaves one core idle at the end. These are the longest
# files, longest first (a clean-clone `make test`, summed per file: test_run 260 s,
# test_analysis, test_cluster, test_validate, test_active 90-110 s, test_full_size 85 s, ...);
# files not listed are short and go last.
LONGEST_FIRST = ("test_run.py", "test_analysis.py", "test_cluster.py", "test_validate.py",
                 "test_active.py", "test_full_size.py", "test_objective.py",
                 "test_sensitivity.py", "test_actuators.py", "test_variants.py",
                 "test_remesh.py", "test_store.py", "test_robustness.py", "test_reference.py",
                 "test_touchdown.py", "test_solve.py", "test_full_disk.py", "test_clearance.py",
                 "test_provenance.py", "test_config_defaults.py", "test_energy.py",
                 "test_impulse_friction.py", "test_architecture.py", "test_stage_cache.py",
                 "test_bundle.py")


def pytest_collection_modifyitems(config, items):
    """Collect the longest files first (a stable sort: every other order is kept)."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


# the sitecustomize.py that injects the faults (see its docstring): on PYTHONPATH, not imported
FAULTS = Path(__file__).resolve().parent / "faults"


@pytest.fixture
def faults_env():
    """``env(base, crash=(), hang=())``: the environment ``base`` (default ``os.environ``)
    for a subprocess in which, and in whose worker processes, the solves of the seeds
    ``crash`` die of SIGSEGV and those of ``hang`` never return (tests/faults/)."""
    def env(base=None, crash=(), hang=()):
        base = dict(os.environ if base is None else base)
        path = [str(FAULTS)] + [p for p in base.get("PYTHONPATH", "").split(os.pathsep) if p]
        return {**base, "PYTHONPATH": os.pathsep.join(path),
                "HTO_TEST_CRASH_SEEDS": ",".join(map(str, crash)),
                "HTO_TEST_HANG_SEEDS": ",".join(map(str, hang))}

    return env


@pytest.fixture(scope="session")
def small():
    """(config, problem, solver) of the reduced flat-ground problem."""
    cfg = compose(SMALL)
    prob = build_problem(cfg)
    return cfg, prob, build_solver(prob)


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
