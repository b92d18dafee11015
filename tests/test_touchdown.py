"""Bounded touch-down (formulation.touchdown_speed): the guard's velocity bounds (eq. 15),
only bounds of the rows every mode has, and their check in ``res_guard_velocity``."""
import dataclasses

from pipeline.compose import compose
from pipeline.solve import solve
from pipeline.verify import verify_trajectory
from presets import SMALL

BOUND = [0.09, 0.3]  # m/s, normal and tangential; the unbounded gait lands at 0.19 m/s


def test_the_touchdown_bound_binds_on_a_gait_solved_without_it(small, first_verified):
    cfg, _, _ = small
    free, _ = first_verified
    assert free.metrics["touchdown_normal_speed"] > 1.5 * BOUND[0]
    bounded_cfg = compose(SMALL + [f"formulation.touchdown_speed=[{BOUND[0]},{BOUND[1]}]"])
    f = dataclasses.replace(cfg.formulation, touchdown_speed=BOUND)
    # the unbounded gait fails the bounded check, in the guard's family
    check = verify_trajectory(dataclasses.replace(cfg, formulation=f), free.trajectory)
    assert "guard_velocity" in check.failed_families
    res = solve(bounded_cfg, seed=free.seed)
    assert res.verified, res.failed_checks
    assert res.metrics["touchdown_normal_speed"] <= BOUND[0] + 1e-6
    assert res.metrics["touchdown_normal_speed"] >= BOUND[0] - 1e-3  # it binds
    assert res.metrics["touchdown_tangential_speed"] <= BOUND[1] + 1e-6
    assert res.cot > free.cot  # a bound that binds costs COT (measured +4.9 %)


LOAD = 50.0  # N on every stance contact before an impact (the robot weighs 328 N)


def test_the_stance_load_binds_on_a_gait_solved_without_it(small, first_verified):
    """formulation.stance_load: lambda_n >= 50 N on the active contacts of the domains that
    end in an impact (the stance foot stays loaded until touch-down); res_normal_force
    checks the derived bound."""
    cfg, _, _ = small
    free, _ = first_verified
    assert free.metrics["min_stance_load"] < 0.8 * LOAD
    f = dataclasses.replace(cfg.formulation, stance_load=LOAD)
    check = verify_trajectory(dataclasses.replace(cfg, formulation=f), free.trajectory)
    assert "normal_force" in check.failed_families
    res = solve(compose(SMALL + [f"formulation.stance_load={LOAD}"]), seed=free.seed)
    assert res.verified, res.failed_checks
    assert LOAD - 1e-6 <= res.metrics["min_stance_load"] <= LOAD + 0.05  # it binds
    assert res.metrics["min_normal_force"] >= -1e-6
    assert res.cot > free.cot
