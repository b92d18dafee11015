"""The active-bound report (pipeline/active.py): the builder's labels of every entry and row,
IPOPT's multipliers on real reduced solves (default config, small mesh), stored and
summarised."""
import json
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pandas as pd
import pytest

import pipeline.solve
from analysis import active as summary
from analysis import table2 as t2
from pipeline import store
from pipeline.active import active_entries, active_report
from pipeline.compose import compose
from pipeline.enums import ContactMode
from pipeline.ipopt import solver_rows
from pipeline.nlp import Problem, build_problem
from pipeline.npmodel import NumpyModel
from pipeline.solve import solve
from pipeline.store import atomic
from pipeline.store.records import record_table
from pipeline.terrain import phi_numpy

from shared import shared_report, solve_and_report

DEFAULT_SMALL = ["nodes=[7,7,7,3]"]  # the default config (with its polish) on a small mesh


@dataclass
class Solved:
    """A solve and the arguments of the active-bound report stored with it."""

    res: pipeline.solve.SolveResult
    prob: Problem
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    tol: float


def _solve(overrides, seed: int = 0) -> Solved:
    """solve() of the default config + overrides and its kept stage's report arguments
    (tests/shared.py)."""
    res, kept = solve_and_report(DEFAULT_SMALL + list(overrides), seed)
    assert res.verified, (res.status, res.failed_checks, res.polish_status)
    return Solved(res, *kept)


@pytest.fixture(scope="module")
def flat(tmp_path_factory) -> Solved:
    """The default method's seed-0 solve, shared with other modules (tests/shared.py); the
    kept stage's problem (the polish, at twice the nodes) rebuilt here: no solver."""
    res, x, lam_x, lam_g, tol, n_nodes = shared_report(tmp_path_factory, DEFAULT_SMALL, 0)
    assert res.verified, (res.status, res.failed_checks, res.polish_status)
    prob = build_problem(compose(DEFAULT_SMALL), 1)
    assert prob.n_nodes == n_nodes and np.allclose(prob.unpack(x)["u"], res.trajectory["u"])
    return Solved(res, prob, x, lam_x, lam_g, tol)


def _rows(prob: Problem, family: str) -> np.ndarray:
    return np.concatenate([np.arange(s.start, s.stop) for s in prob.row_slices[family]])


# ---------------------------------------------------------------------------- labels
def _expected_rows(prob: Problem, block: str):
    """(item, part) of a block's rows, from the robot and the schedule (pipeline.names)."""
    coords = list(prob.geom.coord_names)
    joints = [coords[i] for i in prob.geom.actuated]
    contacts = list(prob.schedule.contacts)
    points = prob.cfg.terrain_formulation.cot_quadrature_points
    table = {"q": coords, "dq": coords, "ddq": coords, "u": joints, "pow_pos": joints,
             "pow_neg": joints, "dt": [""], "step": [""]}
    if block.startswith("qpow"):
        return [(j, f"g{g}") for g in range(points) for j in joints]
    return [(item, "") for item in table.get(block, contacts)]


def test_every_variable_entry_is_labelled_by_block_row_and_column():
    prob = build_problem(compose(DEFAULT_SMALL + ["formulation.cot_quadrature_points=2"]))
    assert len(prob.var_labels) == prob.lbx.size
    for name, blk in prob.blocks.items():
        labs = prob.var_labels[blk.offset:blk.offset + blk.size]
        assert {lab.family for lab in labs} <= {name}
        rows, cols = blk.shape
        assert [(lab.item, lab.part) for lab in labs[:rows]] == _expected_rows(prob, name)
        assert [lab.index for lab in labs] == [j for j in range(cols) for _ in range(rows)]
    # a label names the value unpack() puts at (node, row) of the block
    xv = np.arange(prob.lbx.size, dtype=float)
    u = prob.unpack(xv)["u"]
    i = prob.var_labels.index(("u", "knee_B", "", 5))
    assert u[5, 4] == xv[i] * prob.scale[i]


def _label_values(prob: Problem, xv: np.ndarray) -> dict:
    g = np.asarray(ca.Function("g", [prob.x], [prob.g])(xv)).ravel()
    return dict(zip(prob.row_labels, g))


def test_row_labels_name_family_item_and_node():
    # a ramp (Phi is not just z) with the torque-rate rows (the first stage alone)
    sx = build_problem(compose(DEFAULT_SMALL + ["terrain=ramp_up_0.1", "method=one_stage"]))
    assert len(set(sx.row_labels)) == len(sx.row_labels) == sx.lbg.size
    for fam in sx.row_slices:
        assert {sx.row_labels[i].family for i in _rows(sx, fam)} == {fam}
    assert {"contact_position", "torque_rate"} <= set(sx.row_slices)
    xv = np.random.default_rng(0).uniform(-1, 1, sx.lbx.size)
    by_sx = _label_values(sx, xv)
    # the label's contact and node give the row's value: Phi of that contact at that node
    traj, model = sx.unpack(xv), NumpyModel(sx.geom)
    names = [c.name for c in sx.geom.contacts]
    joints = [sx.geom.coord_names[q] for q in sx.geom.actuated]
    for lab, value in by_sx.items():
        if lab.family == "contact_position":
            p = model.contacts(traj["q"][lab.index], traj["dq"][lab.index])[0][
                names.index(lab.item)]
            assert value == pytest.approx(phi_numpy(sx.cfg.terrain, p[0], p[1]), abs=1e-9)
        if lab.family == "torque_rate":  # joint, first node of the pair
            j, k = joints.index(lab.item), lab.index
            dt = traj["dt"][0, sx.node_domain[k]]
            rate = (traj["u"][k + 1, j] - traj["u"][k, j]) / (0.5 * dt)
            assert value == pytest.approx(rate, rel=1e-9)


# ---------------------------------------------------------------------------- solves
def test_speed_bound_is_active_on_flat_at_the_default_min_speed(flat):
    # the unconstrained gait walks at 0.2-0.3 m/s (issue 12): the default 0.5 m/s binds
    res, prob = flat.res, flat.prob
    assert res.polish_status == "polished"
    assert res.speed == pytest.approx(prob.cfg.terrain_formulation.min_speed, rel=1e-6)
    assert "speed" in res.active_bounds
    (row,) = _rows(prob, "speed")
    assert flat.lam_g[row] < -10 * flat.tol  # at its lower bound: a higher speed costs COT
    rep = active_report(prob, flat.x, flat.lam_x, flat.lam_g, flat.tol)
    assert rep.counts["speed"] == 1 and rep.labels == res.active_bounds


def test_every_active_entry_sits_at_the_bound_its_sign_names(flat):
    prob = flat.prob
    g = np.asarray(ca.Function("g", [prob.x], [prob.g])(flat.x)).ravel()
    for v, lam, lo, hi in ((flat.x, flat.lam_x, prob.lbx, prob.ubx),
                           (g, flat.lam_g, prob.lbg, prob.ubg)):
        idx, upper = active_entries(lam, lo, hi, flat.tol)
        assert idx.size > 0
        bound = np.where(upper, hi[idx], lo[idx])
        gap = np.abs(v[idx] - bound) / np.maximum(1.0, np.abs(bound))  # as the multiplier
        # slack |lam| <= solver.compl_inf_tol = 1e-9 at the polish's end: an entry whose
        # multiplier passes tol is within 1e-9 / tol of its bound (relative above 1)
        assert np.max(gap) < prob.cfg.solver.compl_inf_tol / flat.tol


def test_torque_limit_found_where_it_saturates():
    # a 12 N m knee cannot carry a 33 kg robot's stance knee moment: the limit saturates
    # at this coarse mesh the polished gait draws > 1 % of its work from discretisation
    # error (verify.energy_share would keep stage 1's, tests/test_energy.py): keep the polish
    s = _solve(["robot.knee_torque=12", "verify.energy_share=inf"])
    assert s.res.polish_status == "polished"
    u, limit = s.res.trajectory["u"], s.prob.geom.torque_limit  # [nodes x joints], N m
    joints = [s.prob.geom.coord_names[q] for q in s.prob.geom.actuated]
    assert np.max(np.abs(u[:, joints.index("knee_A")])) == pytest.approx(12.0, rel=1e-6)
    saturated = {j for i, j in enumerate(joints) if np.max(np.abs(u[:, i])) > limit[i] - 1e-3}
    assert "knee_A" in saturated
    assert {lab.split(":")[1] for lab in s.res.active_bounds
            if lab.startswith("torque:")} == saturated
    # each entry active by its multiplier is at the limit of its sign
    blk = s.prob.blocks["u"]
    idx, upper = active_entries(s.lam_x[blk.offset:blk.offset + blk.size],
                                s.prob.lbx[blk.offset:blk.offset + blk.size],
                                s.prob.ubx[blk.offset:blk.offset + blk.size], s.tol)
    at = u.T.reshape(-1, order="F")[idx]  # the block's order: joint within node
    np.testing.assert_allclose(at, np.where(upper, 1, -1) * limit[idx % len(joints)], atol=1e-3)


def test_no_speed_without_a_speed_bound():
    # the first stage alone (at this mesh its free-speed gait draws 1.03 % of its work from
    # discretisation error: the energy-share gate, tests/test_energy.py, is lifted)
    s = _solve(["formulation.min_speed=null", "method=one_stage", "verify.energy_share=inf"])
    (row,) = _rows(s.prob, "speed")
    assert row not in solver_rows(s.prob)  # a free row: not handed over
    assert "speed" not in s.res.active_bounds
    assert 0 < s.res.speed < 0.5  # a free value, slower than the default bound


# ---------------------------------------------------------------------------- synthetic
def test_tolerance_and_sign_of_the_multiplier_decide(flat):
    prob, tol = flat.prob, flat.tol
    i = prob.blocks["dt"].offset  # dt of the first domain
    name = prob.schedule.domains[0].name

    def labels(lam, bound):  # the multiplier per relative change of a bound above 1
        lam_x = flat.lam_x.copy()
        lam_x[i] = lam / max(1.0, abs(bound[i]))
        return active_report(prob, flat.x, lam_x, flat.lam_g, tol).labels

    assert f"duration_upper:{name}" in labels(2 * tol, prob.ubx)
    assert f"duration_lower:{name}" in labels(-2 * tol, prob.lbx)
    assert not {f"duration_upper:{name}", f"duration_lower:{name}"} & \
        set(labels(0.5 * tol, prob.ubx) + labels(-0.5 * tol, prob.lbx))
    # an equality row's multiplier, however large, never counts
    lam_g = flat.lam_g.copy()
    lam_g[_rows(prob, "dynamics")] = 1.0
    assert active_report(prob, flat.x, flat.lam_x, lam_g, tol).counts == \
        active_report(prob, flat.x, flat.lam_x, flat.lam_g, tol).counts
    with pytest.raises(ValueError, match="rows"):  # IPOPT's own lam_g: only its rows
        active_report(prob, flat.x, flat.lam_x, lam_g[solver_rows(prob)], tol)


def test_fixed_entries_are_never_reported():
    # every lower bound "active": lam_n counts only where the schedule lets the contact push
    # (fixed to 0 at inactive contacts and guards), d = tread on stairs never counts
    for terrain, step in (("flat", True), ("stair_up", False)):
        prob = build_problem(compose(DEFAULT_SMALL + [f"terrain={terrain}"]))
        xv = np.where(np.isfinite(prob.lbx), prob.lbx, 0.0)
        rep = active_report(prob, xv, -np.ones(prob.lbx.size), np.zeros(prob.lbg.size), 1e-5)
        assert ("step_length" in rep.labels) is step, terrain
        s = prob.schedule
        for c in s.contacts:
            pushing = sum(s.node_mode(n, k, c) is ContactMode.active
                          for n, k in zip(s.node_domain, s.node_local))
            assert rep.counts.get(f"normal_force_zero:{c}", 0) == pushing, (terrain, c)


# ---------------------------------------------------------------------------- stored
def test_store_round_trip_and_old_records(tmp_path, small, first_verified):
    cfg, _, _ = small
    res, _ = first_verified
    run = tmp_path / "r"
    store.write_result(run, res, {"config_hash": "x"}, cfg)
    # a record from before the report: the same row without the column
    old = dict(res.record(), seed=99)
    old.pop("active_bounds")
    atomic.write_table(record_table({**old, "sweep": "r", "schema_version": 1,
                                     "has_trajectory": False, "trajectory_sha256": ""}),
                       store.record_path(run, "flat", 99))
    df = store.load_records(run)
    new, older = df[df["seed"] == res.seed].iloc[0], df[df["seed"] == 99].iloc[0]
    assert json.loads(new["active_bounds"]) == res.active_bounds == sorted(res.active_bounds)
    assert pd.isna(older["active_bounds"])
    decoded = store.active_bounds(df)
    assert decoded[df["seed"] == res.seed].iloc[0] == tuple(res.active_bounds)
    assert decoded[df["seed"] == 99].iloc[0] is None
    # a run in which no record has the column still loads, with the column missing-filled
    only_old = tmp_path / "o"
    atomic.write_table(record_table({**old, "sweep": "o", "schema_version": 1,
                                     "has_trajectory": False, "trajectory_sha256": ""}),
                       store.record_path(only_old, "flat", 99))
    assert store.load_records(only_old)["active_bounds"].isna().all()


def test_table2_and_report_count_the_labels(tmp_path, small):
    cfg, prob, solver = small
    run = tmp_path / "s"
    results = [solve(cfg, seed=s, prob=prob, solver=solver) for s in range(3)]
    for res in results:
        store.write_result(run, res, {"config_hash": "x"}, cfg)
    records = store.load_records(run)
    ok = [r for r in results if r.verified]
    assert ok, [(r.seed, r.status) for r in results]
    n_speed = sum("speed" in r.active_bounds for r in ok)
    counts = summary.active_counts(records)
    row = counts[(counts["terrain"] == "flat") & (counts["label"] == "speed")].iloc[0]
    assert (row["n_active"], row["n_reported"], row["n_verified"]) == (n_speed, len(ok), len(ok))
    assert summary.summary_line(counts, "speed", "flat") == \
        f"speed bound active in {n_speed}/{len(ok)} flat solves"
    table = t2.table2(records, n_resamples=50)
    assert f"speed {n_speed}/{len(ok)}" in table.loc[0, "active_bounds"]
    assert f"speed {n_speed}/{len(ok)}" in t2.to_markdown(table)
    md = summary.to_markdown(counts)
    assert f"| speed | {n_speed}/{len(ok)} |" in md
    # unverified solves and records without a report are not counted
    lost = records.assign(verified=False)
    assert summary.active_counts(lost).empty
    assert t2.table2(lost, n_resamples=50).loc[0, "active_bounds"] == "–"
    assert isinstance(t2.table2(pd.DataFrame(records.drop(columns="active_bounds")),
                                n_resamples=50).loc[0, "active_bounds"], str)


def test_difference_names_what_bounds_one_group_and_not_the_other():
    def group(*reports):
        return pd.DataFrame({"active_bounds": [json.dumps(r) if r is not None else None
                                               for r in reports]})
    best = group(["speed", "duration_upper:heel_off"], ["speed"], ["speed", "torque:knee_A"])
    # speed in 3/3 of best; heel_off and knee torque in 1/3 only: not its majority
    assert summary.majority(best) == {"speed"}
    other = group(["step_length", "torso_pitch"], ["step_length"], None)  # one without report
    assert summary.majority(other) == {"step_length", "torso_pitch"}  # 1 of 2 reports: half
    assert summary.difference(other, best) == "+step_length +torso_pitch -speed"
    assert summary.difference(best, best) == "="
    assert summary.difference(group(None), best) == "–"
    assert summary.difference(best, best, min_share=0.3) == "="
