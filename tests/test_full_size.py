"""Full-size solves at the paper's node counts [21, 21, 21, 5] (marked slow; CI runs them)."""
import math

import numpy as np
import pytest

from pipeline.compose import compose
from pipeline.solve import solve

pytestmark = pytest.mark.slow


# Flat ground at the paper's node counts with the default method (stage 1, polished at
# twice the nodes: the study's solve, 87 s of the test's 105 s). The climb's geometry is
# exercised at [7,7,7,3] (tests/test_analysis.py, tests/test_active.py): its full-size
# first stage cost another 40 s of `make test` and checked nothing the flat solve does not.
@pytest.mark.parametrize("terrain, seeds, method", [
    pytest.param("flat", (0, 1, 2), "two_stage", id="flat")])
def test_full_size_solve_is_a_verified_walking_gait(terrain, seeds, method):
    cfg = compose([f"terrain={terrain}", f"method={method}"])
    found = []
    for seed in seeds:  # at least one of three random guesses converges
        res = solve(cfg, seed=seed)
        found.append((seed, res.status, res.failed_checks))
        if res.verified:
            break
    else:
        pytest.fail(f"no verified full-size solve: {found}")
    f = cfg.formulation
    assert res.problem_size["n_variables"] > 4000
    assert math.isfinite(res.cot) and res.cot > 0
    if method == "two_stage":
        # the polish was kept and lowered the regularised first stage's COT by more than
        # half (measured 0.0332 -> 0.0113)
        assert res.polish_status == "polished" and res.reg_share < 0.05
        assert res.cot < 0.5 * res.stage1_cot
    else:  # the first stage's regularised COT (measured 0.1042 with seed 0)
        assert res.polish_status == "off" and res.reg_share < 0.5
    assert abs(res.cot_integrated - res.cot) < 0.02 * res.cot
    assert res.speed >= f.min_speed - 1e-6 and res.step_length >= f.d_min - 1e-6
    assert res.residuals["collocation"] < 1e-6 and res.residuals["dynamics"] < 1e-4
    assert res.residuals["contact_velocity"] < cfg.verify.contact_velocity
    assert res.metrics["energy_residual"] < 1e-3
    assert res.metrics["min_normal_force"] >= -1e-6
    q = res.trajectory["q"]
    pitch_bound = abs(cfg.terrain.slope) or f.torso_pitch
    assert np.all(np.abs(q[:, 2]) <= pitch_bound + 1e-9)
    # the hip moves forward by one step, and rises by d tan(alpha) on a ramp
    assert q[-1, 0] - q[0, 0] == pytest.approx(res.step_length, abs=1e-6)
    assert q[-1, 1] - q[0, 1] == pytest.approx(res.step_length * math.tan(cfg.terrain.slope),
                                               abs=1e-6)
    # collocation accuracy at the paper's node counts: every Hermite-Simpson interval,
    # re-integrated with solve_ivp, lands within the default tolerances (1e-3 rad,
    # 5e-2 rad/s); 10 N m more knee torque in the first domain is flagged
    from pipeline.validate_config import ValidateConfig
    from pipeline.drift import collocation_drift
    from pipeline.robot import build_geometry
    from pipeline.schedule import ContactSchedule, trajectory_node_counts

    v = ValidateConfig()
    geom = build_geometry(cfg.robot)
    # the kept gait's own mesh (the polish stage's nodes_factor)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot,
                                        trajectory_node_counts(res.trajectory["domain"]))
    clean = collocation_drift(geom, sched, res.trajectory, v.drift_q, v.drift_dq)
    assert not clean.flagged, [(d.name, d.local_q, d.local_dq) for d in clean.domains]
    bad = {k: np.array(a, copy=True) for k, a in res.trajectory.items()}
    bad["u"][:sched.node_counts[0], 1] += 10.0
    # the corrupted domain alone
    assert collocation_drift(geom, sched, bad, v.drift_q, v.drift_dq, domains=[0]).flagged
