"""The objective and the stages of the default method (pipeline/method.py, pipeline/solve.py):
a COT quadrature the node values cannot cheat (the polish's Gauss points), the polish
lowering the regulariser's share and verifying, a stage not kept ending the sequence, the
warm start onto the polish NLP, and the optional rows (acceleration band, once-per-domain
acceleration row) and IPOPT options that belong to the stages listing them."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from pipeline.collocation import quadrature_power
from pipeline.compose import compose, validate
from pipeline.contact_bounds import ZERO, anchor_node
from pipeline.enums import ConfigError, ContactMode, RowPolicy
from pipeline.ipopt import build_solver, stage_options
from pipeline.method import resolve_stage
from pipeline.nlp import build_problem
from pipeline.schedule import ContactSchedule
from pipeline.solve import solve
from pipeline.verify import verify_trajectory
from presets import DEFAULT_SMALL, EXPLORE_SMALL, SMALL
from shared import shared_solve

POINTS = 8  # the polish's Gauss points (method.stages.1.formulation.cot_quadrature_points)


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


def _with_stages(cfg, stages):
    """``cfg`` with ``method.stages`` replaced, validated like a composed config."""
    out = dataclasses.replace(cfg, method=dataclasses.replace(cfg.method, name="test",
                                                              stages=list(stages)))
    validate(out)
    return out


@pytest.fixture(scope="module")
def default(tmp_path_factory):
    """The default method at [7,7,7,3] (polish at [13,13,13,5]), seed 0: (config, the
    first stage's problem and solver, the solve, the first stage alone; both solves shared
    with other modules, tests/shared.py)."""
    cfg = compose(DEFAULT_SMALL)
    prob = build_problem(cfg, 0)
    solver = build_solver(prob)
    res = shared_solve(tmp_path_factory, DEFAULT_SMALL, 0)
    explore = shared_solve(tmp_path_factory, EXPLORE_SMALL, 0)
    return cfg, prob, solver, res, explore


@pytest.fixture(scope="module")
def polish_nlp(default):
    """The polish's NLP on the first stage's mesh (as a nodes_factor 1 stage or repolish)."""
    return build_problem(default[0], 1, scale_nodes=False)


def test_alternating_nodes_cheat_the_node_quadrature_not_the_gauss_one(default, polish_nlp):
    """The first stage's COT (Simpson on the node slacks) is fooled by a gait with no power
    at any node; the polish's (|power| at 8 Gauss points of the interpolants) is the
    interpolants' integrated COT."""
    _, node_prob, _, _, explore = default
    gauss_prob = polish_nlp
    assert node_prob.cfg.formulation.cot_quadrature_points == 0
    assert gauss_prob.cfg.formulation.cot_quadrature_points == POINTS
    sched, act = node_prob.schedule, list(node_prob.geom.actuated)
    traj = _cheat(explore.trajectory, sched, act)
    node_power = traj["u"] * traj["dq"][:, act]
    assert np.max(np.abs(node_power)) == 0.0  # the cheat: no power at any node
    fine = dataclasses.replace(node_prob.cfg, verify=dataclasses.replace(
        node_prob.cfg.verify, interpolation_points=256))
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


def test_polish_lowers_the_regulariser_share_and_verifies(default):
    """The polish runs from the first stage's gait (the first stage alone, to 1e-9) at
    twice its intervals, lowers the COT and the regulariser's share (measured: 0.031 ->
    0.014, 47 % -> 1.8 %), and verifies where the first stage fails the contact-
    acceleration check at this mesh (1.18 m/s^2 > 1.0): its contacts stay in the band
    (0.5 m/s^2; measured 0.16)."""
    _, _, _, res, explore = default
    assert res.polish_status == "polished", res.message
    assert res.verified
    assert explore.failed_checks == ["contact_acceleration"]
    assert res.residuals["contact_acceleration"] <= 0.5 + 1e-6
    assert np.bincount(res.trajectory["domain"].astype(int)).tolist() == [13, 13, 13, 5]
    assert res.stage1_cot == pytest.approx(explore.cot, rel=1e-9)
    assert res.stage1_iterations == explore.iterations > 0 and res.polish_iterations > 0
    assert res.iterations == res.stage1_iterations + res.polish_iterations
    assert res.reg_share < 0.1 * explore.reg_share
    assert res.cot < 0.5 * res.stage1_cot
    # the Gauss quadrature's COT is the interpolants' COT (measured 1.6 %)
    assert res.cot == pytest.approx(res.cot_integrated, rel=0.02)
    rec = res.record()
    assert (rec["method"], rec["polish_status"]) == ("two_stage", "polished")
    assert rec["stage1_cot"] == res.stage1_cot


def test_a_failed_polish_keeps_stage_one_and_says_so(default):
    """method.stages.1.solver.max_iter=1: the polish cannot converge; the solve keeps the
    first stage's gait, mesh and verdict, and counts the polish's one iteration."""
    base, prob, solver, _, explore = default
    cfg = compose(DEFAULT_SMALL + ["method.stages.1.solver.max_iter=1"])
    assert resolve_stage(cfg, 1).cfg.solver.max_iter == 1
    fresh = dataclasses.replace(prob, derived={})  # the same first stage, its own polish
    res = solve(cfg, seed=0, prob=fresh, solver=solver)
    assert res.polish_status == "failed: Maximum_Iterations_Exceeded", res.polish_status
    assert res.cot == pytest.approx(explore.cot, rel=1e-9)
    assert (res.verified, res.failed_checks) == (explore.verified, explore.failed_checks)
    assert np.bincount(res.trajectory["domain"].astype(int)).tolist() == [7, 7, 7, 3]
    assert res.polish_iterations == 1
    assert res.iterations == explore.iterations + 1


def test_later_stages_run_in_order_and_the_first_not_kept_ends_them(default, monkeypatch):
    """Four stages: explore, polish (the default's), the COT alone back on the first stage's
    mesh (its regulariser off: more than 1 % of its work from discretisation error on this
    mesh, so verify.energy_share rejects it), and the polish again. The third is run from the
    polish's gait and not kept; the fourth never runs; the polish's gait is the result."""
    import pipeline.solve as solve_module

    cfg, prob, solver, one, _ = default
    polish = cfg.method.stages[1]
    cot_alone = dataclasses.replace(polish, name="cot_alone", reg_factor=0.0, nodes_factor=1.0,
                                    per_terrain={})
    again = dataclasses.replace(polish, name="again")
    four = _with_stages(cfg, [*cfg.method.stages, cot_alone, again])
    built = []
    original = solve_module._stage_problem

    def recording(cfg_, prob_, index, scale_nodes=True):
        built.append(index)
        return original(cfg_, prob_, index, scale_nodes)

    monkeypatch.setattr(solve_module, "_stage_problem", recording)
    res = solve(four, seed=0, prob=prob, solver=solver)  # stages 0, 1: the default's
    assert res.polish_status == "polished 1/3; cot_alone rejected: energy_share", res.message
    assert built == [1, 2]  # in order; the fourth stage is never built nor run
    assert prob.derived[("stage", 2, True)][0].cfg.formulation.reg_acceleration == 0.0
    assert res.verified and res.cot == pytest.approx(one.cot, rel=1e-9)
    assert res.stage1_iterations == one.stage1_iterations
    assert res.polish_iterations > one.polish_iterations  # the rejected stage's iterations
    assert res.iterations == res.stage1_iterations + res.polish_iterations


def test_once_per_domain_acceleration_row_sits_at_one_knot_per_domain():
    """The polish's acceleration_rows=once_per_domain: J qddot + Jdot qdot = 0 at one even
    inner knot of each domain, on every contact active there."""
    st = resolve_stage(compose(DEFAULT_SMALL), 1)
    f = st.cfg.formulation
    assert f.acceleration_rows is RowPolicy.once_per_domain
    s = ContactSchedule.from_config(st.cfg.schedule, st.cfg.robot, st.cfg.nodes)
    assert s.node_counts == [13, 13, 13, 5]
    for n, d in enumerate(s.domains):
        k_anchor = anchor_node(s, n)
        assert k_anchor % 2 == 0 and 0 < k_anchor < d.nodes - 1
        for c in s.contacts:
            rows = [k for k in range(d.nodes) if s.node_bounds(n, k, c, f).acc_n == ZERO]
            active = s.node_mode(n, k_anchor, c) is ContactMode.active
            assert rows == ([k_anchor] if active else [])


def test_warm_start_carries_the_solution_to_the_polish_problem(default, polish_nlp):
    """On the same mesh the polish problem's start (pipeline.warmstart.transfer_primal)
    satisfies its own rows where the first stage's solution did."""
    from pipeline.warmstart import transfer_primal

    _, prob, _, _, explore = default
    pprob = polish_nlp
    xv = prob.pack(explore.trajectory)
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


def test_complementarity_tolerance_and_warm_start_reach_ipopt_per_stage():
    """solver.compl_inf_tol reaches IPOPT only where set: the polish's own 1e-9 (a stage
    key wins over the run's), the first stage's from solver.compl_inf_tol; the warm-start
    options only in a stage that starts from the previous one."""
    cfg = compose(DEFAULT_SMALL)
    explore, polish = stage_options(resolve_stage(cfg, 0)), stage_options(resolve_stage(cfg, 1))
    assert "ipopt.compl_inf_tol" not in explore and polish["ipopt.compl_inf_tol"] == 1e-9
    assert "ipopt.warm_start_init_point" not in explore
    assert polish["ipopt.warm_start_init_point"] == "yes"
    cfg = compose(DEFAULT_SMALL + ["solver.compl_inf_tol=1e-8",
                                   "method.stages.1.solver.compl_inf_tol=1e-10"])
    assert stage_options(resolve_stage(cfg, 0))["ipopt.compl_inf_tol"] == 1e-8
    assert stage_options(resolve_stage(cfg, 1))["ipopt.compl_inf_tol"] == 1e-10
    for key, named in (("solver.compl_inf_tol", r"^solver\.compl_inf_tol"),
                       ("method.stages.1.solver.compl_inf_tol",
                        r"^method\.stages\.1: solver\.compl_inf_tol")):
        with pytest.raises(ConfigError, match=named):
            compose(DEFAULT_SMALL + [f"{key}=0"])


def test_acceleration_band_bounds_the_rows_of_the_stages_listing_it():
    """formulation.acceleration_band: the same contact_acceleration rows, bounded +-band at
    active nodes without a row, free elsewhere; only in a stage whose rows list
    acceleration_band (the default's polish, the one-stage method's only stage)."""
    def bounds(cfg, stage):
        prob = build_problem(cfg, stage, scale_nodes=False)  # all on [7,7,7,3]
        idx = np.concatenate([np.arange(s.start, s.stop)
                              for s in prob.row_slices["contact_acceleration"]])
        return prob.lbg[idx], prob.ubg[idx]

    cfg = compose(DEFAULT_SMALL)
    lo0, _ = bounds(cfg, 0)  # the first stage: no acceleration row at all, no band
    assert not np.isfinite(lo0).any()
    lo, hi = bounds(compose(SMALL), 0)  # one_stage: the band at every active node
    assert lo.shape == lo0.shape  # the same rows
    banded = np.isfinite(lo)
    assert banded.any() and np.all(lo[banded] == -0.5) and np.all(hi[banded] == 0.5)
    plo, _ = bounds(cfg, 1)  # the polish: one row per domain, the band elsewhere
    anchors = np.sum(plo == 0)
    assert anchors > 0 and np.sum(plo == -0.5) == np.sum(banded) - anchors
    alone, _ = bounds(compose(DEFAULT_SMALL + ["method.stages.1.rows=[torque_rate]"]), 1)
    assert np.sum(alone == 0) == anchors and not np.any(alone == -0.5)  # rows, no band
