"""Energy the discretisation supplies (issue 12): the verifier's ``energy_share`` check (the
energy audit per |work| of the step) and the opt-in rows ``energy_balance``
(formulation.energy_balance, pipeline/nlp/cost.py)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from pipeline.compose import compose
from pipeline.nlp import build_problem
from pipeline.solve import polish_config, solve
from presets import PRE_ISSUE_12

SMALL = ["nodes=[7,7,7,3]", *PRE_ISSUE_12]
# a coarse mesh's COT-alone polish (50 ms torque rise time, domain-duration bounds)
POLISH = ["nodes=[11,11,11,5]", *PRE_ISSUE_12, "solver.polish=true", "solver.polish_reg_factor=0",
          "robot.torque_rise_time=0.05", "formulation.duration_bounds=[0.01,0.4]"]


def _rows(prob, xv) -> np.ndarray:
    g = ca.Function("g", [prob.x], [prob.g])(xv).full().ravel()
    return prob.row_values(g)["energy_balance"]


def test_energy_rows_one_per_domain_in_the_last_stage_only():
    cfg = compose(SMALL + ["formulation.energy_balance=true", "solver.polish=true"])
    assert "energy_balance" not in build_problem(cfg).row_slices  # stage 1: none
    prob = build_problem(polish_config(cfg))
    slices = prob.row_slices["energy_balance"]
    assert len(slices) == prob.schedule.n_domains == 4
    rows = np.concatenate([np.arange(s.start, s.stop) for s in slices])
    assert np.all(prob.ubg[rows] == 0.0) and np.all(np.isneginf(prob.lbg[rows]))


def test_energy_rows_vanish_on_a_solution_and_see_energy_gained(first_verified):
    """On a verified gait each domain's Δ(T + V) equals the actuators' work (rows ~ 0 m);
    giving the end of domain 1 10 % more velocity is energy nobody supplied: its row > 0."""
    res = first_verified[0]
    prob = build_problem(compose(SMALL + ["formulation.energy_balance=true"]))
    arrays = {k: v for k, v in res.trajectory.items() if k in prob.blocks}
    rows = _rows(prob, prob.pack(arrays))
    assert np.max(np.abs(rows)) < 1e-4  # m: 1e-4 m x m g ~ 0.03 J
    end = prob.schedule.domain_nodes(0).stop - 1
    arrays["dq"] = arrays["dq"].copy()
    arrays["dq"][end] *= 1.1
    gained = _rows(prob, prob.pack(arrays))
    assert gained[0] > 1e-3 and abs(gained[1]) < 1e-4  # only domain 1 changed


def test_energy_share_rejects_a_polish_that_draws_on_the_discretisation():
    """The coarse mesh's polished gait verifies every other check but takes > 1 % of its
    work from discretisation error; the gate keeps stage 1 (0.03 %), which is measured."""
    gated = solve(compose(POLISH), seed=0)
    assert gated.polish_status == "rejected: energy_share", gated.polish_status
    assert gated.verified and gated.residuals["energy_share"] < 1e-3
    free = solve(compose(POLISH + ["verify.energy_share=inf"]), seed=0)
    assert free.polish_status == "polished" and free.verified
    assert free.residuals["energy_share"] > 0.01
    assert free.cot < gated.cot  # what the share buys: a lower claimed COT
