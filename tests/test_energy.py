"""Energy the discretisation supplies: the verifier's ``energy_share`` check (the energy
audit's residual per |work| of the step) gating which stage of a solve is kept."""
from __future__ import annotations

from pipeline.compose import compose
from pipeline.method import resolve_stage
from pipeline.solve import solve
from pipeline.verify import verify_trajectory

# the default method with its polish on the first stage's mesh (nodes_factor 1): at
# [9,9,9,3] the polish converges with 4.7 % of its work from discretisation error
# (measured; at [11,11,11,5] 1.8 %, at the default nodes_factor 2 0.6 %)
COARSE_POLISH = ["nodes=[9,9,9,3]", "method.stages.1.nodes_factor=1"]


def test_energy_share_rejects_a_polish_that_draws_on_the_discretisation():
    """The coarse polish, with the gate lifted, is kept: it verifies and its COT is far below
    the first stage's, but it draws > 1 % of its work from discretisation error; under the
    default tolerance the same gait fails the energy share alone, so the default method keeps
    the first stage instead (the stage gate itself: tests/test_objective.py)."""
    cfg = compose(COARSE_POLISH + ["verify.energy_share=inf"])
    free = solve(cfg, seed=0)
    assert free.polish_status == "polished" and free.verified
    assert free.residuals["energy_share"] > 0.01
    assert free.cot < 0.6 * free.stage1_cot  # measured 0.0164 against 0.0329
    # the polish's configuration (the first stage's mesh) under the default tolerances
    polish = resolve_stage(compose(COARSE_POLISH), 1).cfg
    gated = verify_trajectory(polish, free.trajectory)
    assert gated.failed_families == ["energy_share"], gated.residuals