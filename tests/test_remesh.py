"""A gait carried onto another mesh (issue 12's refinement study): the interpolants of
pipeline.collocation.resample_domain, pipeline.warmstart.remesh_primal and the polish from a
remeshed gait, pipeline.solve.repolish."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline import store
from pipeline.collocation import resample_domain
from pipeline.compose import compose
from pipeline.nlp import build_problem
from pipeline.provenance import provenance
from pipeline.solve import repolish, solve
from pipeline.verify import verify_trajectory
from pipeline.warmstart import remesh_primal
from presets import PRE_ISSUE_12

ROOT = Path(__file__).resolve().parent.parent
REDUCED = ["nodes=[11,11,11,5]", *PRE_ISSUE_12]
# the COT alone, a 50 ms torque rise time, and domain-duration bounds (per-interval dt caps
# would give the finer mesh longer domains: another feasible set)
POLISH = ["solver.polish=true", "solver.polish_reg_factor=0", "robot.torque_rise_time=0.05",
          "formulation.duration_bounds=[0.01,0.4]",
          "verify.energy_share=inf"]  # the coarse mesh's energy error: tests/test_energy.py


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


def test_the_same_mesh_gives_back_the_gait(small, first_verified):
    """remesh_primal at the gait's own node counts is the gait (to round-off and IPOPT's
    bound tolerance: values a hair outside a bound are clipped onto it)."""
    _, prob, _ = small
    res = first_verified[0]
    arrays = prob.unpack(remesh_primal(prob, res.trajectory))
    for name in ("q", "dq", "ddq", "u", "lam_n", "dt", "step", "imp_n"):
        np.testing.assert_allclose(arrays[name], res.trajectory[name], rtol=1e-9, atol=1e-7,
                                   err_msg=name)


@pytest.fixture(scope="module")
def polished():
    """A polished reduced flat gait (COT alone, 50 ms torque rise time)."""
    res = solve(compose(REDUCED + POLISH), seed=0)
    assert res.verified and res.polish_status == "polished", res.polish_status
    return res


def test_repolish_at_the_same_mesh_stays_at_the_gait(polished):
    """From its own gait, the polish ends where it started: the same COT and step, on the
    config's own nodes (solver.polish_nodes_factor is for solve's stage 1 -> polish)."""
    cfg = compose(REDUCED + POLISH + ["solver.polish_nodes_factor=2"])
    again = repolish(cfg, polished.trajectory, seed=0)
    assert again.verified, (again.polish_status, again.failed_checks)
    assert again.cot == pytest.approx(polished.cot, rel=2e-3)
    assert again.step_time == pytest.approx(polished.step_time, rel=2e-3)
    assert np.bincount(again.trajectory["domain"].astype(int)).tolist() == [11, 11, 11, 5]


def test_repolish_at_twice_the_nodes_verifies_the_same_gait(polished):
    """The refined gait verifies at [21,21,21,9] and stays the same gait (step time within
    5 %); its COT moves by the discretisation error of the coarse mesh (measured -20 %:
    [11,11,11,5] is far from converged, docs/benchmarks.md), the regulariser stays off."""
    cfg = compose(["nodes=[21,21,21,9]", *PRE_ISSUE_12] + POLISH)
    fine = repolish(cfg, polished.trajectory, seed=0)
    assert fine.verified, (fine.polish_status, fine.failed_checks)
    assert fine.stage1_iterations == 0 and fine.polish_iterations > 0
    assert build_problem(cfg).schedule.node_counts == [21, 21, 21, 9]
    assert fine.step_time == pytest.approx(polished.step_time, rel=0.05)
    assert 0.7 * polished.cot < fine.cot < polished.cot
    assert fine.reg_share == pytest.approx(0.0, abs=1e-12)  # the COT alone
    assert fine.guess_source == "remeshed gait"


def _bench(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _refine_bench():
    return _bench("refine")


def test_refine_bench_polishes_a_stored_gait_and_writes_its_table(stored_run, tmp_path, capsys):
    """bench/refine.py on a real run folder: the stored gait at its own mesh, polished with
    the regulariser x 1e-3 (the stored config's polish factor; an override lifts the energy
    gate, which this coarse mesh's polish fails): the COT drops, and the row names the gait,
    the level and its change against x1 (0 at x1 itself)."""
    run, res, _ = stored_run
    out = tmp_path / "refine.json"
    code = _refine_bench().main(["--run", str(run), "--terrains", "flat", "--factors", "1",
                                 "--out", str(out), "verify.energy_share=inf"])
    assert code == 0
    row = json.loads(out.read_text())["rows"][0]
    own = np.bincount(res.trajectory["domain"].astype(int)).tolist()
    assert (row["terrain"], row["seed"], row["nodes"]) == ("flat", res.seed, own)
    assert row["verified"] and row["cot_change_vs_x1"] == 0.0
    assert row["cot"] < 0.9 * res.cot  # the regulariser's share of stage 1 is gone
    assert "flat" in capsys.readouterr().out
    empty = _refine_bench().main(["--run", str(run), "--terrains", "stair_up",
                                  "--out", str(tmp_path / "none.json")])
    assert empty == 2


def test_the_polish_on_a_finer_mesh_carries_stage_1_over(polished, tmp_path):
    """solver.polish_nodes_factor=2: stage 1 at [11,11,11,5] (the same stage 1 as without
    it), the polish and the stored trajectory at [21,21,21,9]; the gait is the same (step
    time within 5 %) and verifies there, and its COT is below stage 1's. Stored and read
    back, the record's configuration is on the trajectory's mesh and re-verifies it."""
    cfg = compose(REDUCED + POLISH + ["solver.polish_nodes_factor=2"])
    res = solve(cfg, seed=0)
    assert res.verified and res.polish_status == "polished", (res.polish_status,
                                                             res.failed_checks)
    assert res.stage1_cot == pytest.approx(polished.stage1_cot, rel=1e-9)
    assert res.stage1_iterations == polished.stage1_iterations
    assert np.bincount(res.trajectory["domain"].astype(int)).tolist() == [21, 21, 21, 9]
    assert len(res.dt) == 4 and res.polish_iterations > 0
    assert res.step_time == pytest.approx(polished.step_time, rel=0.05)
    assert res.cot < 0.9 * res.stage1_cot
    store.write_result(tmp_path, res, provenance(cfg), cfg)
    rec = store.load_records(tmp_path).iloc[0]
    assert json.loads(rec["n_nodes"]) == [11, 11, 11, 5]  # the configuration's (stage 1)
    stored = store.record_config(rec)
    assert stored.nodes == [21, 21, 21, 9] == store.node_counts(rec)
    arrays = store.trajectory_arrays(store.load_trajectories(tmp_path, "flat", [0]))
    assert verify_trajectory(stored, arrays).verified
    out = tmp_path / "fidelity.json"  # bench/fidelity.py reads the same record
    assert _bench("fidelity").main(["--run", str(tmp_path), "--out", str(out)]) == 0
    row = json.loads(out.read_text())["rows"][0]
    assert (row["verified"], row["best_cot"]) == (1, pytest.approx(res.cot, rel=1e-12))
    assert row["trajectory_nodes"] == {"[21, 21, 21, 9]": 1}
    gap = abs(res.cot - res.cot_integrated) / res.cot_integrated
    assert row["max_cot_gap"] == pytest.approx(gap, rel=1e-9)
    assert row["targets"]["cot_agreement"] == (gap <= 0.01)


def test_polish_nodes_factor_must_be_positive():
    from pipeline.config import ConfigError
    with pytest.raises(ConfigError, match="solver.polish_nodes_factor"):
        compose(["solver.polish_nodes_factor=0"])
