"""Objective fidelity (issue 12): a COT quadrature the node values cannot cheat, the polish
stage, and the once-per-domain contact-acceleration row."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from pipeline.collocation import quadrature_power
from pipeline.compose import compose
from pipeline.contact_bounds import ZERO, anchor_node
from pipeline.enums import ContactMode
from pipeline.nlp import build_problem
from pipeline.schedule import ContactSchedule
from pipeline.solve import solve
from pipeline.verify import verify_trajectory
from presets import PRE_ISSUE_12

# the polish mechanics at a coarse mesh, whose polished gaits draw > 1 % of their work from
# discretisation error (verify.energy_share rejects them; tests/test_energy.py)
REDUCED = ["nodes=[11,11,11,5]", "verify.energy_share=inf", *PRE_ISSUE_12]
POINTS = 8


def _cheat(traj: dict, sched: ContactSchedule, act: list) -> dict:
    """Alternate u and qdot node by node so that u qdot = 0 at every node.

    Torques live on the interval midpoints (where qdot is set to 0) and joint rates on the
    knots (where u is set to 0): the node-sampled power is zero, the power on the
    interpolants (Hermite qdot, quadratic u) is not.
    """
    out = {k: np.array(v, copy=True) for k, v in traj.items()}
    mids = [iv.km for iv in sched.intervals]
    knots = sorted({k for iv in sched.intervals for k in (iv.k0, iv.k1)})
    out["u"][knots] = 0.0
    out["u"][mids] = 30.0 * np.sign(np.arange(len(mids)) % 2 - 0.5)[:, None]
    dq = out["dq"][:, act]
    dq[mids] = 0.0
    dq[knots] = 2.0
    out["dq"][:, act] = dq
    return out


def _slacks_at_points(traj: dict, sched: ContactSchedule, act: list, points: int):
    """The smallest power slacks p+, p- >= 0 with p+ - p- = u qdot at every Gauss point."""
    power = quadrature_power(traj["q"], traj["dq"], traj["u"], traj["dt"], sched.intervals,
                             act, points)
    return np.maximum(power, 0.0), np.maximum(-power, 0.0)


@pytest.fixture(scope="module")
def stage1():
    cfg = compose(REDUCED)
    return cfg, solve(cfg, seed=0)


def test_alternating_nodes_cheat_the_node_quadrature_not_the_gauss_one(stage1):
    cfg, res = stage1
    assert res.verified
    gauss_cfg = compose(REDUCED + [f"formulation.cot_quadrature_points={POINTS}"])
    node_prob, gauss_prob = build_problem(cfg), build_problem(gauss_cfg)
    sched, act = node_prob.schedule, list(node_prob.geom.actuated)
    traj = _cheat(res.trajectory, sched, act)
    node_power = traj["u"] * traj["dq"][:, act]
    assert np.max(np.abs(node_power)) == 0.0  # the cheat: no power at any node
    fine = dataclasses.replace(cfg, verify=dataclasses.replace(cfg.verify,
                                                                 interpolation_points=256))
    integrated = verify_trajectory(fine, traj).metrics["cot_integrated"]
    assert integrated > 0.05  # the interpolants do work

    empty = np.zeros(node_prob.blocks["qpow_pos"].shape)  # no Gauss points: empty blocks
    node_x = dict(traj, pow_pos=np.zeros_like(node_power), pow_neg=np.zeros_like(node_power),
                  qpow_pos=empty, qpow_neg=empty)
    node_cot = float(node_prob.objective_terms(node_prob.pack(node_x))[0])
    pos, neg = _slacks_at_points(traj, sched, act, POINTS)
    gauss_x = dict(node_x, qpow_pos=pos, qpow_neg=neg)
    xv = gauss_prob.pack(gauss_x)
    gauss_cot = float(gauss_prob.objective_terms(xv)[0])
    # the slacks above satisfy the NLP's own quadrature rows
    g = np.array(ca.Function("g", [gauss_prob.x], [gauss_prob.g])(xv)).ravel()
    rows = gauss_prob.row_values(g)["power_quadrature"]
    assert np.max(np.abs(rows)) < 1e-9 * max(1.0, np.max(pos + neg))

    assert node_cot < 1e-12  # the node-sampled COT is fooled entirely
    assert gauss_cot == pytest.approx(integrated, rel=0.02)


def test_polish_lowers_the_regulariser_share_and_verifies(stage1):
    _, plain = stage1
    cfg = compose(REDUCED + ["formulation.acceleration_rows=once_per_domain",
                             "solver.polish=true"])  # stage 1 on the nodes, stage 2 Gauss
    res = solve(cfg, seed=0)
    assert res.polish_status == "polished", res.message
    assert res.verified
    assert res.stage1_iterations > 0 and res.polish_iterations > 0
    assert res.iterations == res.stage1_iterations + res.polish_iterations
    assert res.reg_share < 0.5 * plain.reg_share
    assert res.cot < res.stage1_cot
    # the Gauss quadrature's COT is the interpolants' COT
    assert res.cot == pytest.approx(res.cot_integrated, rel=0.02)
    rec = res.record()
    assert rec["polish_status"] == "polished" and rec["stage1_cot"] == res.stage1_cot


def test_a_failed_polish_keeps_stage_one_and_says_so(stage1):
    cfg = compose(REDUCED + ["solver.polish=true", "solver.polish_max_iter=1"])
    res = solve(cfg, seed=0)
    assert res.polish_status.startswith("failed: ")
    assert res.verified and res.cot == pytest.approx(stage1[1].cot, rel=1e-9)


def test_once_per_domain_acceleration_row_sits_at_one_knot_per_domain():
    cfg = compose(REDUCED + ["formulation.acceleration_rows=once_per_domain"])
    s = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    for n, d in enumerate(s.domains):
        k_anchor = anchor_node(s, n)
        assert k_anchor % 2 == 0 and 0 < k_anchor < d.nodes - 1 or d.nodes == 3
        for c in s.contacts:
            rows = [k for k in range(d.nodes)
                    if s.node_bounds(n, k, c, cfg.formulation).acc_n == ZERO]
            active = s.node_mode(n, k_anchor, c) is ContactMode.active
            assert rows == ([k_anchor] if active else [])


def test_warm_start_carries_the_solution_to_the_polish_problem(stage1):
    """The polish problem's start satisfies its own rows where stage 1's solution did."""
    from pipeline.solve import polish_config
    from pipeline.warmstart import transfer_primal

    cfg, res = stage1
    prob = build_problem(cfg)
    pcfg = polish_config(dataclasses.replace(cfg, solver=dataclasses.replace(
        cfg.solver, polish=True, polish_quadrature_points=POINTS)))
    assert pcfg.formulation.cot_quadrature_points == POINTS
    pprob = build_problem(pcfg)
    xv = prob.pack(res.trajectory)
    x2 = transfer_primal(prob, pprob, xv)
    g1 = np.array(ca.Function("g", [prob.x], [prob.g])(xv)).ravel()
    g2 = np.array(ca.Function("g", [pprob.x], [pprob.g])(x2)).ravel()
    rows1, rows2 = prob.row_values(g1), pprob.row_values(g2)
    for family in ("dynamics", "collocation_mid", "collocation_end", "impact_momentum"):
        np.testing.assert_allclose(rows2[family], rows1[family], rtol=0, atol=1e-12)
    assert np.max(np.abs(rows2["power_quadrature"])) < 1e-9
    # within IPOPT's bound relaxation (1e-8 relative) of the bounds, as stage 1 ended
    assert np.all(x2 >= pprob.lbx - 1e-7) and np.all(x2 <= pprob.ubx + 1e-7)
    # the node power slacks are fixed at 0 in the polish problem, their rows free
    assert np.all(pprob.blocks["pow_pos"].ub == 0.0)
    power = pprob.row_slices["power"][0]
    assert np.all(np.isinf(pprob.lbg[power])) and np.all(np.isinf(pprob.ubg[power]))


def test_polish_continuation_reaches_the_cot_alone_and_keeps_each_step_verified(stage1):
    """Curvature-regularised polish (x 1e-4), then the COT alone (factor 0) from it."""
    base = REDUCED + ["solver.polish=true", "solver.polish_regulariser=curvature",
                      "solver.polish_reg_factor=1e-4"]
    one = solve(compose(base), seed=0)
    two = solve(compose(base + ["solver.polish_continuation=[0]"]), seed=0)
    assert one.polish_status == "polished" and one.verified and one.reg_share > 0
    assert two.polish_status == "polished" and two.verified, two.polish_status
    assert two.reg_share == pytest.approx(0.0, abs=1e-12)  # no regulariser left
    assert two.cot < one.cot < one.stage1_cot  # each step lowers the COT
    assert two.cot == pytest.approx(two.cot_integrated, rel=0.02)  # 1 % at default nodes
    assert two.stage1_iterations == one.stage1_iterations  # the same stage 1
    assert two.polish_iterations > one.polish_iterations
    assert two.iterations == two.stage1_iterations + two.polish_iterations


def test_a_first_polish_step_not_kept_skips_the_continuation(stage1):
    """A first step that cannot converge (one iteration) keeps stage 1; no later step runs."""
    cfg = compose(REDUCED + ["solver.polish=true", "solver.polish_continuation=[0,0]"])
    cfg = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, polish_max_iter=1))
    res = solve(cfg, seed=0)
    assert res.polish_status.startswith("failed: ")  # the first step: no step kept
    assert res.verified and res.cot == pytest.approx(stage1[1].cot, rel=1e-9)
    assert res.polish_iterations <= 1  # the first step's one iteration, no later step


@pytest.mark.parametrize("key, value", [("solver.polish_continuation", "[0.5,2]"),
                                        ("solver.polish_compl_inf_tol", "0")])
def test_bad_polish_settings_fail_naming_the_key(key, value):
    from pipeline.enums import ConfigError
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        compose(REDUCED + [f"{key}={value}"])


def test_polish_complementarity_tolerance_reaches_ipopt_only_when_set():
    from pipeline.ipopt import polish_options
    cfg = compose(REDUCED + ["solver.polish_compl_inf_tol=1e-10"])
    assert polish_options(cfg.solver)["ipopt.compl_inf_tol"] == 1e-10
    assert "ipopt.compl_inf_tol" not in polish_options(compose(REDUCED).solver)


def test_acceleration_band_bounds_the_rows_of_the_last_stage_only():
    """formulation.acceleration_band: the same contact_acceleration rows, bounded +-band at
    active nodes without a row, free elsewhere; in a polished solve only in the polish."""
    from pipeline.solve import polish_config

    def bounds(cfg):
        prob = build_problem(cfg)
        idx = np.concatenate([np.arange(s.start, s.stop)
                              for s in prob.row_slices["contact_acceleration"]])
        return prob.lbg[idx], prob.ubg[idx]

    lo0, hi0 = bounds(compose(REDUCED))
    lo, hi = bounds(compose(REDUCED + ["formulation.acceleration_band=0.5"]))
    assert lo.shape == lo0.shape  # the same rows
    assert not np.isfinite(lo0).any()  # default: no acceleration row at all
    banded = np.isfinite(lo)
    assert banded.any() and np.all(lo[banded] == -0.5) and np.all(hi[banded] == 0.5)
    cfg = compose(REDUCED + ["formulation.acceleration_band=0.5", "solver.polish=true"])
    assert not np.isfinite(bounds(cfg)[0]).any()  # stage 1 of a polished solve
    plo, phi = bounds(polish_config(cfg))  # the polish: one row per domain, the band elsewhere
    assert np.sum(plo == 0) > 0 and np.sum(plo == -0.5) == np.sum(banded) - np.sum(plo == 0)


def test_polish_with_acceleration_band_keeps_the_contact_at_rest():
    """The COT alone (factor 0) with the band verifies, and no active contact accelerates
    beyond the band at any node."""
    cfg = compose(REDUCED + ["solver.polish=true", "solver.polish_reg_factor=0",
                             "formulation.acceleration_band=0.5"])
    res = solve(cfg, seed=0)
    assert res.polish_status == "polished" and res.verified, res.polish_status
    assert res.reg_share == pytest.approx(0.0, abs=1e-12)
    assert res.residuals["contact_acceleration"] <= 0.5 + 1e-6
