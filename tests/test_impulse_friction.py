"""Impacts inside the friction cone: rows ``impulse_friction`` (pipeline/nlp/transitions.py)
and their check ``res_impulse_friction`` (pipeline/verify/transitions.py)."""
import dataclasses

import numpy as np
import pytest

from pipeline.compose import compose
from pipeline.nlp import build_problem
from pipeline.solve import solve
from pipeline.verify import verify_trajectory
from presets import SMALL


def _gated(cfg):
    return dataclasses.replace(cfg, verify=dataclasses.replace(cfg.verify, impulse_friction=1e-5))


def test_an_impulse_outside_the_cone_fails_the_gated_check(small, first_verified):
    """|Lambda_t| > mu Lambda_n is measured always and fails verification once gated."""
    cfg, _, _ = small
    res, _ = first_verified
    traj = {k: np.array(v, copy=True) for k, v in res.trajectory.items()}
    i, n = np.unravel_index(np.argmax(traj["imp_n"]), traj["imp_n"].shape)
    assert traj["imp_n"][i, n] > 0.1  # a real impact (N s)
    mu = cfg.terrain.friction
    traj["imp_t"][i, n] = 2.0 * mu * traj["imp_n"][i, n]
    check = verify_trajectory(cfg, traj)
    assert check.residuals["impulse_friction"] == pytest.approx(mu * traj["imp_n"][i, n])
    assert check.metrics["max_impulse_friction_ratio"] >= 2.0 - 1e-9
    assert "impulse_friction" not in check.failed_families  # default: measured, not gating
    assert "impulse_friction" in verify_trajectory(_gated(cfg), traj).failed_families


def test_the_rows_keep_every_impulse_in_the_cone():
    """Off, the rows are free (dropped before IPOPT); on, a solve's impulses stay inside."""
    off = build_problem(compose(SMALL))
    rows = np.concatenate([np.arange(s.start, s.stop) for s in off.row_slices["impulse_friction"]])
    assert rows.size == 2 * 4 * 4 and np.all(np.isneginf(off.lbg[rows]))  # 2 x contacts x domains
    cfg = compose(SMALL + ["formulation.impulse_friction=true", "verify.impulse_friction=1e-6"])
    on = build_problem(cfg)
    assert np.all(on.lbg[rows] == 0.0) and np.all(np.isposinf(on.ubg[rows]))
    res = next(r for r in (solve(cfg, seed=s, prob=on) for s in range(4)) if r.verified)
    assert res.residuals["impulse_friction"] <= 1e-6
    assert res.metrics["max_impulse_friction_ratio"] <= 1.0 + 1e-6
    assert res.trajectory["imp_n"].max() > 0.1  # it does have impacts
