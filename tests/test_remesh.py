"""A gait carried onto another mesh: the interpolants of pipeline.collocation.resample_domain,
pipeline.warmstart.remesh_primal, the default method's polish on twice the first stage's
intervals (stored and read back on its own mesh), and the later stages from a stored gait
(pipeline.solve.repolish, bench/refine.py)."""
from __future__ import annotations

import dataclasses
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline import store
from pipeline.collocation import resample_domain
from pipeline.compose import compose
from pipeline.config import ConfigError
from pipeline.ipopt import build_solver
from pipeline.nlp import build_problem
from pipeline.provenance import provenance
from pipeline.solve import repolish, solve
from pipeline.verify import verify_trajectory
from pipeline.warmstart import remesh_primal
from presets import DEFAULT_SMALL, EXPLORE_SMALL
from shared import shared_solve

ROOT = Path(__file__).resolve().parent.parent
FINE = [13, 13, 13, 5]  # the polish's mesh: twice the intervals of DEFAULT_SMALL's [7,7,7,3]


def _mesh(res) -> list:
    return np.bincount(res.trajectory["domain"].astype(int)).tolist()


def test_resampling_is_exact_on_cubic_positions_and_linear_controls():
    """Hermite reproduces a cubic from its rates; piecewise linear reproduces a line."""
    duration, old, new = 0.3, 7, 13  # 3 intervals -> 6
    t, t_new = np.linspace(0, duration, old), np.linspace(0, duration, new)
    q = np.column_stack([1 + 2 * t - t**2 + 4 * t**3, 3 * t**3])
    dq = np.column_stack([2 - 2 * t + 12 * t**2, 9 * t**2])
    exact = np.column_stack([1 + 2 * t_new - t_new**2 + 4 * t_new**3, 3 * t_new**3])
    np.testing.assert_allclose(resample_domain(q, dq, duration / 3, new), exact, atol=1e-13)
    u = np.column_stack([3 - 2 * t])
    np.testing.assert_allclose(resample_domain(u, None, duration / 3, new)[:, 0],
                               3 - 2 * t_new, atol=1e-13)
    coarse = resample_domain(q, dq, duration / 3, 3)  # and down: first, middle, last
    np.testing.assert_allclose(coarse[[0, -1]], q[[0, -1]], atol=1e-13)


@pytest.fixture(scope="module")
def polished(tmp_path_factory):
    """The default method at [7,7,7,3], seed 0 (the polish at [13,13,13,5]), its first
    stage alone, and a run folder holding the solve: (config, solve, first stage, folder)."""
    cfg = compose(DEFAULT_SMALL)
    res = shared_solve(tmp_path_factory, DEFAULT_SMALL, 0)  # tests/shared.py
    assert res.verified and res.polish_status == "polished", (res.polish_status,
                                                             res.failed_checks)
    explore = shared_solve(tmp_path_factory, EXPLORE_SMALL, 0)
    run = tmp_path_factory.mktemp("polished_run")
    store.write_result(run, res, provenance(cfg), cfg)
    return cfg, res, explore, run


def test_the_same_mesh_gives_back_the_gait(polished):
    """remesh_primal at the gait's own node counts is the gait (to round-off and IPOPT's
    bound tolerance: values a hair outside a bound are clipped onto it)."""
    res = polished[1]
    prob = build_problem(compose([f"nodes=[{','.join(map(str, FINE))}]"]), 0)
    arrays = prob.unpack(remesh_primal(prob, res.trajectory))
    for name in ("q", "dq", "ddq", "u", "lam_n", "dt", "step", "imp_n"):
        np.testing.assert_allclose(arrays[name], res.trajectory[name], rtol=1e-9, atol=1e-7,
                                   err_msg=name)


def test_the_polish_on_a_finer_mesh_carries_stage_1_over(polished, tmp_path):
    """The default method: the first stage at [7,7,7,3] (the same as that stage alone),
    the polish and the stored trajectory at [13,13,13,5]; the gait is the same (step time
    within 5 %, measured -2.8 %) and verifies there, its COT below half the first stage's
    (measured 0.0142 against 0.0313). Stored and read back, the record's configuration is
    on the trajectory's mesh and re-verifies it."""
    cfg, res, explore, run = polished
    assert res.stage1_cot == pytest.approx(explore.cot, rel=1e-9)
    assert res.stage1_iterations == explore.iterations
    assert _mesh(res) == FINE and _mesh(explore) == [7, 7, 7, 3]
    assert len(res.dt) == 4 and res.polish_iterations > 0
    assert res.step_time == pytest.approx(explore.step_time, rel=0.05)
    assert res.cot < 0.5 * res.stage1_cot
    rec = store.load_records(run).iloc[0]
    assert json.loads(rec["n_nodes"]) == [7, 7, 7, 3]  # the configuration's (stage 1)
    stored = store.record_config(rec)
    assert stored.nodes == FINE == store.node_counts(rec)
    arrays = store.trajectory_arrays(store.load_trajectories(run, "flat", [0]))
    assert verify_trajectory(stored, arrays).verified
    out = tmp_path / "fidelity.json"  # bench/fidelity.py reads the same record
    assert _bench("fidelity").main(["--run", str(run), "--out", str(out)]) == 0
    row = json.loads(out.read_text())["rows"][0]
    assert (row["verified"], row["best_cot"]) == (1, pytest.approx(res.cot, rel=1e-12))
    assert row["trajectory_nodes"] == {str(FINE): 1}
    gap = abs(res.cot - res.cot_integrated) / res.cot_integrated
    assert row["max_cot_gap"] == pytest.approx(gap, rel=1e-9)
    assert row["targets"]["cot_agreement"] == (gap <= 0.01)


def test_repolish_at_twice_the_nodes_verifies_the_same_gait(polished):
    """The polished gait carried onto [25,25,25,9] and polished there (the later stages
    only, on the config's own nodes: the stage's nodes_factor is for the first stage's mesh)
    verifies and stays the same gait (step time within 5 %, measured +1.2 %); its COT moves
    by the discretisation error of the coarser mesh (measured -19 %), its energy share
    shrinks with it (measured 0.85 % -> 0.06 %), the regulariser's share stays the polish's
    (measured 1.8 % -> 2.0 %; the first stage's is 47 %)."""
    _, res, explore, _ = polished
    cfg = compose(["nodes=[25,25,25,9]"])
    fine = repolish(cfg, res.trajectory, seed=0)
    assert fine.verified, (fine.polish_status, fine.failed_checks)
    assert fine.polish_status == "polished" and fine.guess_source == "remeshed gait"
    assert fine.stage1_iterations == 0 and fine.polish_iterations > 0
    assert _mesh(fine) == [25, 25, 25, 9]
    assert fine.step_time == pytest.approx(res.step_time, rel=0.05)
    assert 0.7 * res.cot < fine.cot < res.cot
    assert fine.residuals["energy_share"] < 0.2 * res.residuals["energy_share"]
    assert fine.reg_share < 0.05 < explore.reg_share


def _bench(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_refine_bench_repolishes_a_stored_gait_at_its_own_mesh(polished, tmp_path, capsys):
    """bench/refine.py on a real run folder at x1: the stored gait polished again on its own
    mesh (pipeline.solve.repolish, not the stage's nodes_factor) ends where it started, the
    same COT and step time; the row names the gait, the level and its change against x1
    (0 at x1 itself)."""
    _, res, _, run = polished
    out = tmp_path / "refine.json"
    code = _bench("refine").main(["--run", str(run), "--terrains", "flat", "--factors", "1",
                                  "--out", str(out)])
    assert code == 0
    row = json.loads(out.read_text())["rows"][0]
    assert (row["terrain"], row["seed"], row["nodes"]) == ("flat", res.seed, FINE)
    assert row["verified"] and row["cot_change_vs_x1"] == 0.0
    assert row["cot"] == pytest.approx(res.cot, rel=2e-3)
    assert row["step_time"] == pytest.approx(res.step_time, rel=2e-3)
    assert row["iterations"] > 0
    assert "flat" in capsys.readouterr().out
    empty = _bench("refine").main(["--run", str(run), "--terrains", "stair_up",
                                   "--out", str(tmp_path / "none.json")])
    assert empty == 2


def test_a_stage_nodes_factor_must_be_positive():
    with pytest.raises(ConfigError, match=r"method\.stages\.1\.nodes_factor"):
        compose(["method.stages.1.nodes_factor=0"])
