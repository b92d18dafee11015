"""The torque-rate limit (robot.torque_rise_time, pipeline/nlp/actuators.py): rows derived from
the robot, the verifier's re-check, and the bound binding a polished COT (issue 12)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.compose import compose
from pipeline.enums import ConfigError
from pipeline.nlp import build_problem
from pipeline.solve import solve
from pipeline.verify import verify_trajectory
from presets import PRE_ISSUE_12

# the polish mechanics at a coarse mesh, whose polished gaits draw > 1 % of their work from
# discretisation error (verify.energy_share rejects them; tests/test_energy.py)
REDUCED = ["nodes=[11,11,11,5]", "verify.energy_share=inf", *PRE_ISSUE_12]
POLISH = ["solver.polish=true", "solver.polish_reg_factor=0"]  # one step: the COT alone


def _max_rate(traj: dict, prob) -> np.ndarray:
    """max over node pairs of a domain of |du/dt| per joint (N m/s), from stored arrays."""
    worst = np.zeros(prob.geom.nu)
    for n in range(prob.schedule.n_domains):
        nodes = prob.schedule.domain_nodes(n)
        rate = np.abs(np.diff(traj["u"][nodes], axis=0)) / (0.5 * traj["dt"][0, n])
        worst = np.maximum(worst, rate.max(axis=0))
    return worst


@pytest.mark.parametrize("nodes", [[7, 7, 7, 3], [11, 9, 13, 5]])
def test_rows_and_limits_follow_the_robot_and_any_node_count(nodes):
    cfg = compose([f"nodes=[{','.join(map(str, nodes))}]", *PRE_ISSUE_12,
                   "robot.torque_rise_time=0.05"])
    prob = build_problem(cfg)
    rows = np.concatenate([np.arange(s.start, s.stop) for s in prob.row_slices["torque_rate"]])
    assert rows.size == prob.geom.nu * sum(m - 1 for m in nodes)  # pairs within each domain
    limit = np.array([80, 80, 60, 80, 80, 60]) / 0.05  # conf/robot/amber3.yaml / rise time
    ub = prob.ubg[rows].reshape(-1, prob.geom.nu)
    np.testing.assert_allclose(ub, np.broadcast_to(limit, ub.shape))
    np.testing.assert_allclose(prob.lbg[rows], -prob.ubg[rows])
    assert "torque_rate" not in build_problem(compose(REDUCED)).row_slices  # default: none


def test_rows_belong_to_the_last_stage():
    from pipeline.solve import polish_config
    cfg = compose(REDUCED + ["robot.torque_rise_time=0.05", "solver.polish=true"])
    assert "torque_rate" not in build_problem(cfg).row_slices  # stage 1 of a polished solve
    assert "torque_rate" in build_problem(polish_config(cfg)).row_slices


def test_bad_rise_time_fails_naming_the_key():
    with pytest.raises(ConfigError, match="robot.torque_rise_time"):
        compose(REDUCED + ["robot.torque_rise_time=0"])


def test_verifier_catches_a_torque_faster_than_the_actuator(first_verified, small):
    cfg, prob, _ = small
    res, _ = first_verified
    # the rise time at which the fastest joint (relative to its limit) is exactly at it
    critical = np.min(prob.geom.torque_limit / _max_rate(res.trajectory, prob))
    for rise, ok in ((0.5 * critical, True), (2.0 * critical, False)):
        rcfg = dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot,
                                                                  torque_rise_time=rise))
        ver = verify_trajectory(rcfg, res.trajectory)
        assert ver.passed["limits"] is ok, (rise, ver.residuals["limits"])


def test_rate_limit_binds_the_polished_cot_and_is_reported():
    """Without a rate limit the polished COT drives the torques bang-bang (measured: 20x the
    limit); with a 50 ms rise time the same polish verifies with the rate at the limit,
    reported as active."""
    free = solve(compose(REDUCED + POLISH), seed=0)
    limited = solve(compose(REDUCED + POLISH + ["robot.torque_rise_time=0.05"]), seed=0)
    prob = build_problem(compose(REDUCED + ["robot.torque_rise_time=0.05"]))
    limit = prob.geom.torque_rate_limit
    assert free.polish_status == limited.polish_status == "polished", limited.polish_status
    assert free.verified and limited.verified
    assert np.max(_max_rate(free.trajectory, prob) / limit) > 5.0  # far beyond 50 ms
    ratio = _max_rate(limited.trajectory, prob) / limit
    assert np.max(ratio) == pytest.approx(1.0, abs=1e-3)
    assert any(lab.startswith("torque_rate:") for lab in limited.active_bounds)
    assert not any(lab.startswith("torque_rate:") for lab in free.active_bounds)
    assert limited.cot > free.cot  # a constraint can only cost COT (same gait family)
