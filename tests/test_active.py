"""The active-bound report (pipeline/active.py) on real reduced solves, stored and summarised."""
import json

import numpy as np
import pandas as pd
import pytest

from analysis import active as summary
from analysis import table2 as t2
from pipeline import store
from pipeline.active import active_report, at_bound
from pipeline.compose import compose
from pipeline.nlp import build_problem
from pipeline.solve import build_solver, solve
from pipeline.store import atomic
from pipeline.store.records import record_table
from presets import PRE_ISSUE_12

SMALL = ["nodes=[7,7,7,3]", *PRE_ISSUE_12]


def _first_verified(overrides, seeds=range(4)):
    cfg = compose(SMALL + list(overrides))
    prob = build_problem(cfg)
    solver = build_solver(prob, cfg.solver)
    tried = []
    for seed in seeds:
        res = solve(cfg, seed=seed, prob=prob, solver=solver)
        tried.append((seed, res.status, res.failed_checks))
        if res.verified:
            return cfg, prob, res
    pytest.fail(f"no verified solve for {overrides}: {tried}")


def _xv(prob, res):
    """The NLP vector of a stored solution (trajectory arrays -> x)."""
    return prob.pack({name: res.trajectory[name] for name in prob.blocks
                      if name in res.trajectory})


def test_speed_bound_found_when_it_must_bind():
    # 0.7 m/s is above the speed the unconstrained gait chooses (0.2-0.3 m/s, issue 12):
    # the optimum sits on the bound, and the report must say so
    cfg, prob, res = _first_verified(["formulation.min_speed=0.7"])
    assert res.speed == pytest.approx(0.7, rel=1e-4)
    assert "speed" in res.active_bounds
    rep = active_report(prob, _xv(prob, res), cfg.verify.active_tol)
    assert rep.counts["speed"] == 1 and rep.labels == res.active_bounds


def test_torque_limit_found_when_it_saturates():
    # a 12 N m knee cannot carry a 33 kg robot's stance knee moment: the limit saturates
    cfg, prob, res = _first_verified(["robot.knee_torque=12"])
    u = res.trajectory["u"]  # [nodes x joints]
    knee = [i for i, q in enumerate(prob.geom.actuated) if prob.geom.coord_names[q] ==
            "knee_A"][0]
    assert np.max(np.abs(u[:, knee])) == pytest.approx(12.0, rel=1e-4)  # 2e-4 N m: mu/z
    assert "torque:knee_A" in res.active_bounds
    assert all(lab.startswith(("torque:knee", "speed", "duration", "swing", "impulse",
                               "ground", "joint", "torso", "normal", "friction", "step"))
               for lab in res.active_bounds)


def test_no_speed_without_a_speed_bound():
    cfg, prob, res = _first_verified(["formulation.min_speed=null"])
    assert not np.isfinite(prob.lbg[prob.row_slices["speed"][0]]).any()
    assert "speed" not in res.active_bounds
    # the solve is not trivially at some other speed bound either: it is a free value
    assert res.speed > 0


def test_tolerance_separates_at_and_off_the_bound(small, first_verified):
    cfg, prob, _ = small
    res, _ = first_verified
    tol = cfg.verify.active_tol
    traj = {name: res.trajectory[name].copy() for name in prob.blocks if name in res.trajectory}
    lo, hi = prob.blocks["dt"].lb[0], prob.blocks["dt"].ub[0]
    name = prob.schedule.domains[0].name
    for offset, expected in ((0.0, True), (0.5 * tol, True), (3 * tol, False), (1e-3, False)):
        traj["dt"][0, 0] = hi[0] - offset  # physical s; the bound is 0.04 s < 1: tol in s
        labels = active_report(prob, prob.pack(traj), tol).labels
        assert (f"duration_upper:{name}" in labels) is expected, (offset, labels)
        assert f"duration_lower:{name}" not in labels
    traj["dt"][0, 0] = lo[0] + 0.5 * tol
    assert f"duration_lower:{name}" in active_report(prob, prob.pack(traj), tol).labels
    # the relative part: a bound above 1 is compared with tol * |b|
    assert at_bound(100.0 - 50 * tol, 100.0, tol) and not at_bound(100.0 - 200 * tol, 100.0, tol)
    assert not at_bound(1.0, np.inf, tol).any()


def test_fixed_variables_are_never_reported(small, first_verified):
    cfg, prob, _ = small
    res, _ = first_verified
    # lam_n is fixed to 0 at inactive contacts and guards: zero there is no "normal force
    # zero"; every reported normal_force_zero entry is at a node where lam_n may be > 0
    lam = res.trajectory["lam_n"]  # [nodes x contacts]
    free = (prob.blocks["lam_n"].lb.T == 0) & (prob.blocks["lam_n"].ub.T > 0)
    rep = active_report(prob, _xv(prob, res), cfg.verify.active_tol)
    for i, c in enumerate(prob.schedule.contacts):
        n = int(np.sum(free[:, i] & (np.abs(lam[:, i]) <= cfg.verify.active_tol)))
        assert rep.counts.get(f"normal_force_zero:{c}", 0) == n


def test_fixed_step_on_stairs_is_not_reported():
    # every variable at its lower bound: on flat ground d = d_min is reported, on stairs
    # d = tread is fixed and never is
    for terrain, expected in (("flat", True), ("stair_up", False)):
        prob = build_problem(compose(SMALL + [f"terrain={terrain}"]))
        xv = np.where(np.isfinite(prob.lbx), prob.lbx, 0.0)
        assert ("step_length" in active_report(prob, xv, 1e-4).labels) is expected, terrain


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
