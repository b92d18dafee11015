"""Real IPOPT solves of a reduced problem, independent verification, guesses, the CLI."""
import hashlib
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import ContactMode
from pipeline.compose import compose
from pipeline.guess import random_guess
from pipeline.nlp import build_problem
from pipeline.solve import solve
from pipeline.verify import verify_trajectory

from presets import SMALL

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def solved(small, first_verified):
    cfg, prob, _ = small
    return cfg, prob, first_verified[0]


def _digest(x):
    return hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest()


def test_guess_is_deterministic_and_within_bounds(small):
    cfg, prob, _ = small
    a = random_guess(prob, cfg.guess, 0, "flat", 3)
    b = random_guess(prob, cfg.guess, 0, "flat", 3)
    assert _digest(a) == _digest(b)
    assert not np.array_equal(a, random_guess(prob, cfg.guess, 0, "flat", 4))
    assert not np.array_equal(a, random_guess(prob, cfg.guess, 0, "ramp_up_0.1", 3))
    assert not np.array_equal(a, random_guess(prob, cfg.guess, 1, "flat", 3))
    assert np.all(a >= prob.lbx) and np.all(a <= prob.ubx)
    # bit for bit in a fresh process too
    code = ("import hashlib, numpy as np; from pipeline.compose import compose; "
            "from pipeline.nlp import build_problem; from pipeline.guess import random_guess;"
            f"c = compose({SMALL!r}); p = build_problem(c); "
            "x = random_guess(p, c.guess, 0, 'flat', 3); "
            "print(hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == _digest(a)


def test_problem_bounds_come_from_the_schedule(small):
    cfg, prob, _ = small
    lb = prob.unpack(prob.lbx)
    ub = prob.unpack(prob.ubx)
    sched = prob.schedule
    for j in range(prob.n_nodes):
        n, k = prob.node_domain[j], prob.node_local[j]
        for i, c in enumerate(sched.contacts):
            if sched.node_mode(n, k, c) is ContactMode.active:
                assert lb["lam_n"][j, i] == 0 and ub["lam_n"][j, i] == math.inf
            else:  # inactive and guard: forces fixed to zero by bounds (eq. 14, 15)
                assert lb["lam_n"][j, i] == ub["lam_n"][j, i] == 0
                assert ub["lam_tp"][j, i] == ub["lam_tm"][j, i] == 0
    # each domain's duration in [0.01, 0.4] s: dt_n = 2 T_n / (M_n - 1), [7, 7, 7, 3] nodes
    lo, hi = cfg.formulation.duration_bounds
    steps = np.array([3, 3, 3, 1])
    assert lb["dt"].ravel() == pytest.approx(lo / steps, rel=1e-12)
    assert ub["dt"].ravel() == pytest.approx(hi / steps, rel=1e-12)
    paper = build_problem(compose(SMALL + ["formulation=paper"]))
    assert paper.unpack(paper.lbx)["dt"].ravel().tolist() == [1e-5] * 4
    # the same variables in both formulations: only bounds differ (Sec. IV-A)
    assert paper.x.shape == prob.x.shape
    assert paper.g.shape == prob.g.shape


def test_reduced_solve_converges_and_verifies(solved):
    cfg, prob, res = solved
    assert res.status == "Solve_Succeeded"
    assert res.iterations > 0 and res.wall_s > 0
    assert 0 < res.eval_share < 1
    # physics, recomputed independently
    assert math.isfinite(res.cot) and res.cot > 0
    assert math.isfinite(res.cot_integrated) and res.cot_integrated > 0
    assert res.cot_consistent
    assert res.step_length >= cfg.formulation.d_min - 1e-6
    assert res.speed >= cfg.formulation.min_speed - 1e-6
    assert res.residuals["collocation"] < 1e-6
    assert res.residuals["dynamics"] < 1e-4
    assert res.residuals["periodicity"] < 1e-6
    assert res.metrics["min_normal_force"] >= -1e-6
    assert res.metrics["max_friction_ratio"] <= cfg.terrain.friction + 1e-6
    assert res.metrics["min_swing_height"] >= -1e-4
    assert res.metrics["max_swing_height"] >= cfg.formulation.clearance - 1e-6
    assert res.metrics["energy_residual"] < cfg.verify.energy
    assert res.metrics["impact_loss"] >= -1e-6  # impacts dissipate
    # the velocity cubic's COT: 2.2 % from the position cubic's on this gait (a polished
    # gait at this mesh: 50 %, docs/verification.md)
    assert res.metrics["cot_integrated_velocity"] == pytest.approx(
        res.metrics["cot_integrated"], rel=0.05)
    traj = res.trajectory
    assert np.all(np.abs(traj["q"][:, 2]) <= cfg.formulation.torso_pitch + 1e-9)
    assert np.all(np.diff(traj["t"]) >= 0)
    assert res.step_time == pytest.approx(traj["t"][-1], rel=1e-9)


@pytest.mark.parametrize("corrupt, family", [
    (lambda t: t["q"].__setitem__((5, 4), t["q"][5, 4] + 1e-3), "collocation"),
    (lambda t: t["u"].__setitem__((5, 0), t["u"][5, 0] + 1.0), "dynamics"),
    (lambda t: t["lam_n"].__setitem__((5, 2), 5.0), "inactive_force"),
    (lambda t: t["q"].__setitem__((-1, 4), t["q"][-1, 4] + 1e-3), "periodicity"),
    (lambda t: t["dq"].__setitem__((-1, 4), t["dq"][-1, 4] + 0.1), "impact_momentum"),
    (lambda t: t["dt"].__setitem__((0, 1), 0.001), "limits"),
    (lambda t: t["q"].__setitem__((slice(None), 1), t["q"][:, 1] + 0.01), "contact_position"),
    (lambda t: t["q"].__setitem__((slice(None), 1), t["q"][:, 1] - 0.05), "swing_clearance"),
    (lambda t: t["dq"].__setitem__((13, 1), t["dq"][13, 1] + 5.0), "guard_velocity"),
    (lambda t: t["lam_tp"].__setitem__((2, 0), t["lam_tp"][2, 0] + 1e3), "friction_cone"),
    (lambda t: t["q"].__setitem__((7, 3), t["q"][7, 3] + 1e-3), "boundary_continuity"),
    (lambda t: t["imp_n"].__setitem__((0, 1), -0.5), "impact_impulse"),
])
def test_corrupted_solution_fails_verification(solved, corrupt, family):
    cfg, prob, res = solved
    traj = {k: np.array(v, copy=True) for k, v in res.trajectory.items()}
    assert verify_trajectory(cfg, traj).verified
    corrupt(traj)
    check = verify_trajectory(cfg, traj)
    assert not check.verified
    assert family in check.failed_families, check.residuals


def test_negative_normal_force_is_caught(solved):
    cfg, prob, res = solved
    traj = {k: np.array(v, copy=True) for k, v in res.trajectory.items()}
    j = 2  # a flat-foot node: heel active
    traj["lam_n"][j, 0] = -1.0
    check = verify_trajectory(cfg, traj)
    assert {"normal_force", "dynamics"} <= set(check.failed_families)


def test_one_check_per_residual_family():
    """verify_trajectory is a list of check_<family>() (the stored columns res_<family>)."""
    from pipeline.verify import CHECKS, FAMILIES

    assert [family for family, _, _ in CHECKS] == list(FAMILIES)
    for family, check, _ in CHECKS:
        assert check.__name__ == f"check_{family}" and check.__doc__, family


def test_failed_solve_is_a_value(small):
    cfg, prob, _ = small
    cfg2 = compose(SMALL + ["solver.max_iter=3"])
    res = solve(cfg2, seed=0, prob=prob)
    assert not res.success and not res.verified
    assert res.status == "Maximum_Iterations_Exceeded"
    assert res.message.startswith("IPOPT")
    assert res.record()["status"] == res.status


def _run(*args):
    return subprocess.run([sys.executable, "-m", "pipeline.solve", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_cli_prints_key_value_lines_and_json(solved):
    _, _, res = solved
    out = _run("terrain=flat", f"seed={res.seed}", *SMALL)
    assert out.returncode == 0, out.stderr
    kv = dict(line.split(": ", 1) for line in out.stdout.strip().splitlines() if ": " in line)
    for key in ("status", "verified", "iterations", "wall_s", "cot", "step_time",
                "step_length", "dt"):
        assert key in kv
    assert kv["verified"] == "true"
    assert float(kv["cot"]) == pytest.approx(res.cot, rel=1e-5)
    # the same record as JSON (a solve stopped after 40 iterations: half the time)
    js = _run("terrain=flat", f"seed={res.seed}", "output=json", "solver.max_iter=40", *SMALL)
    rec = json.loads(js.stdout)
    assert rec["status"] == "Maximum_Iterations_Exceeded" and rec["iterations"] == 40
    assert rec["verified"] is False and len(rec["dt"]) == 4


@pytest.mark.parametrize("args, words", [
    (["terrain=nope"], "terrain"),  # Hydra's own errors
    (["no_such_key=1"], "no_such_key"),
    (["schedule.domains.0.modes.A_heel=stuck"], "stuck"),
    (["solver.linear_solver=ma57", "solver.hsllib=/nonexistent/libhsl.so"], "solver.hsllib"),
    (["solver=ipopt_ma57"], "could not use 'ma57'"),  # ours, printed by the command line
])
def test_cli_rejects_bad_config_before_solving(args, words):
    out = _run(*args)
    assert out.returncode != 0
    assert words in out.stderr, out.stderr
    assert "status:" not in out.stdout


# ConfigErrors of the typed config itself, which the command line prints as the cases above
# (one interpreter per case cost 3 s each)
@pytest.mark.parametrize("args, words", [
    (["nodes=[10,11,11,5]"], "odd node count"),
    (["formulation.dt_bounds=[0.04,0.005]"], "formulation.dt_bounds"),
    (["solver.linear_solver=ma99"], "solver.linear_solver"),
    (["robot.mass=-3"], "robot.mass"),
    (["terrain.friction=0"], "terrain.friction"),
])
def test_a_bad_config_does_not_compose(args, words):
    from pipeline.config import ConfigError

    with pytest.raises(ConfigError, match=re.escape(words)):
        compose(args)


def test_urdf_export_cli(tmp_path):
    pin = pytest.importorskip("pinocchio")
    path = tmp_path / "amber3.urdf"
    out = subprocess.run([sys.executable, "-m", "pipeline.model", "--urdf", str(path)],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == 9
    assert sum(i.mass for i in model.inertias) == pytest.approx(33.4, rel=1e-6)
    for name in ("A_heel", "A_toe", "B_heel", "B_toe"):
        assert model.existFrame(name)


def test_each_stage_hands_ipopt_its_own_options():
    """The first stage from the guess with the early-restoration heuristic; the polish warm
    started, with its barrier, iteration cap and complementarity; glibc accepts mallopt."""
    from pipeline.ipopt import keep_freed_memory, stage_options
    from pipeline.method import resolve_stage

    cfg = compose([])
    explore, polish = (stage_options(resolve_stage(cfg, i)) for i in (0, 1))
    assert explore["ipopt.expect_infeasible_problem"] == "yes"
    assert explore["ipopt.mu_init"] == 1e-3 and "ipopt.warm_start_init_point" not in explore
    assert "ipopt.compl_inf_tol" not in explore
    assert polish["ipopt.expect_infeasible_problem"] == "no"
    assert polish["ipopt.warm_start_init_point"] == "yes" and polish["ipopt.mu_init"] == 1e-6
    assert polish["ipopt.compl_inf_tol"] == 1e-9 and polish["ipopt.max_iter"] == 3000
    import platform
    if platform.system() == "Linux" and platform.libc_ver()[0] == "glibc":
        assert keep_freed_memory() is True


def test_free_rows_are_not_handed_to_ipopt():
    import numpy as np

    from pipeline.nlp import build_problem
    from pipeline.solve import solver_rows

    prob = build_problem(compose(["terrain=ramp_up_0.1", "nodes=[7,7,7,3]"]))
    rows = solver_rows(prob)
    free = ~np.isfinite(prob.lbg) & ~np.isfinite(prob.ubg)
    assert rows.size == prob.lbg.size - free.sum() and free.sum() > 0
    assert np.all(np.isfinite(prob.lbg[rows]) | np.isfinite(prob.ubg[rows]))
