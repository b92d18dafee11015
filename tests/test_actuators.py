"""The torque-rate limit (robot.torque_rise_time, pipeline/nlp/actuators.py): rows derived from
the robot in the stages whose rows list torque_rate, the verifier's re-check, and the bound
binding the default method's polished COT."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.compose import compose
from pipeline.enums import ConfigError
from pipeline.nlp import build_problem
from pipeline.solve import solve
from pipeline.verify import verify_trajectory
from presets import DEFAULT_SMALL, SMALL
from shared import shared_solve

RISE = 0.05  # s, robot.torque_rise_time of conf/robot/amber3.yaml


def _max_rate(traj: dict, prob) -> np.ndarray:
    """max over node pairs of a domain of |du/dt| per joint (N m/s), from stored arrays."""
    worst = np.zeros(prob.geom.nu)
    for n in range(prob.schedule.n_domains):
        nodes = prob.schedule.domain_nodes(n)
        rate = np.abs(np.diff(traj["u"][nodes], axis=0)) / (0.5 * traj["dt"][0, n])
        worst = np.maximum(worst, rate.max(axis=0))
    return worst


def _rows(prob) -> np.ndarray:
    return np.concatenate([np.arange(s.start, s.stop) for s in prob.row_slices["torque_rate"]])


@pytest.mark.parametrize("nodes", [[7, 7, 7, 3], [11, 9, 13, 5]])
def test_rows_and_limits_follow_the_robot_and_any_node_count(nodes):
    """The polish's rows: one per joint and node pair of a domain, on its mesh (twice the
    intervals), each within +- the torque limit over the robot's rise time."""
    prob = build_problem(compose([f"nodes=[{','.join(map(str, nodes))}]"]), 1)
    assert prob.schedule.node_counts == [2 * m - 1 for m in nodes]
    rows = _rows(prob)
    assert rows.size == prob.geom.nu * sum(m - 1 for m in prob.schedule.node_counts)
    limit = np.array([80, 80, 60, 80, 80, 60]) / RISE  # conf/robot/amber3.yaml / rise time
    ub = prob.ubg[rows].reshape(-1, prob.geom.nu)
    np.testing.assert_allclose(ub, np.broadcast_to(limit, ub.shape))
    np.testing.assert_allclose(prob.lbg[rows], -prob.ubg[rows])


def test_rows_belong_to_the_stages_that_list_them():
    """Default method: the polish's rows list torque_rate, the first stage's do not; the
    one-stage method's only stage lists them; no rise time, no rows anywhere."""
    cfg = compose(DEFAULT_SMALL)
    assert "torque_rate" not in build_problem(cfg, 0).row_slices
    assert "torque_rate" in build_problem(cfg, 1, scale_nodes=False).row_slices
    assert "torque_rate" in build_problem(compose(SMALL), 0).row_slices
    off = compose(DEFAULT_SMALL + ["method.stages.1.rows=[acceleration_band]"])
    assert "torque_rate" not in build_problem(off, 1, scale_nodes=False).row_slices
    none = compose(DEFAULT_SMALL + ["robot.torque_rise_time=null"])
    assert "torque_rate" not in build_problem(none, 1, scale_nodes=False).row_slices


def test_bad_rise_time_fails_naming_the_key():
    with pytest.raises(ConfigError, match="robot.torque_rise_time"):
        compose(DEFAULT_SMALL + ["robot.torque_rise_time=0"])


@pytest.fixture(scope="module")
def polished(tmp_path_factory):
    """The default method at [7,7,7,3], seed 0, with the robot's 50 ms rise time and
    without a rate limit: (limited, free, the polish's problem)."""
    limited = shared_solve(tmp_path_factory, DEFAULT_SMALL, 0)
    free = solve(compose(DEFAULT_SMALL + ["robot.torque_rise_time=null"]), seed=0)
    return limited, free, build_problem(compose(DEFAULT_SMALL), 1)


def test_verifier_catches_a_torque_faster_than_the_actuator(polished):
    """The polish without a rate limit is a gait the robot cannot execute: the verifier's
    limits check fails it at the robot's 50 ms, and passes or fails it about the rise time
    at which its fastest joint (relative to its limit) is exactly at it."""
    _, free, prob = polished
    cfg = prob.cfg  # the polish's configuration, on the trajectory's mesh
    assert verify_trajectory(cfg, free.trajectory).passed["limits"] is False
    critical = np.min(prob.geom.torque_limit / _max_rate(free.trajectory, prob))
    for rise, ok in ((0.5 * critical, True), (2.0 * critical, False)):
        rcfg = dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot,
                                                                  torque_rise_time=rise))
        ver = verify_trajectory(rcfg, free.trajectory)
        assert ver.passed["limits"] is ok, (rise, ver.residuals["limits"])


def test_rate_limit_binds_the_polished_cot_and_is_reported(polished):
    """Without a rate limit the polished COT drives the torques faster than the actuators
    (measured: 5.8x the 50 ms limit); with it the same polish verifies with the rate at the
    limit, reported as active, at a higher COT (measured 0.0142 against 0.0132)."""
    limited, free, prob = polished
    limit = prob.geom.torque_rate_limit
    assert free.polish_status == limited.polish_status == "polished", limited.polish_status
    assert free.verified and limited.verified
    assert free.stage1_cot == pytest.approx(limited.stage1_cot, rel=1e-9)  # the same stage 1
    assert np.max(_max_rate(free.trajectory, prob) / limit) > 4.0  # far beyond 50 ms
    ratio = _max_rate(limited.trajectory, prob) / limit
    assert np.max(ratio) == pytest.approx(1.0, abs=1e-3)
    assert any(lab.startswith("torque_rate:") for lab in limited.active_bounds)
    assert not any(lab.startswith("torque_rate:") for lab in free.active_bounds)
    assert limited.cot > free.cot  # a constraint can only cost COT (same gait family)
