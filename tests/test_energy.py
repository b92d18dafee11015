"""Energy the discretisation supplies: the verifier's ``energy_share`` check (the energy
audit's residual per |work| of the step) gating which stage of a solve is kept."""
from __future__ import annotations

import pytest

from pipeline.compose import compose
from pipeline.solve import solve

# the default method with its polish on the first stage's mesh (nodes_factor 1): at
# [11,11,11,5] the first stage verifies (energy share 0.03 %), the polish converges with
# 1.8 % of its work from discretisation error (at the default nodes_factor 2: 0.6 %)
COARSE_POLISH = ["nodes=[11,11,11,5]", "method.stages.1.nodes_factor=1"]


def test_energy_share_rejects_a_polish_that_draws_on_the_discretisation():
    """The coarse polish passes every other check but draws > 1 % of its work from
    discretisation error: the gate keeps the first stage (its share measured: 0.03 %).
    With the gate lifted the same polish is kept, and its lower COT is what the share buys."""
    gated = solve(compose(COARSE_POLISH), seed=0)
    assert gated.polish_status == "rejected: energy_share", gated.polish_status
    assert gated.verified and gated.residuals["energy_share"] < 1e-3
    assert gated.cot == pytest.approx(gated.stage1_cot, rel=1e-12)  # the first stage kept
    free = solve(compose(COARSE_POLISH + ["verify.energy_share=inf"]), seed=0)
    assert free.polish_status == "polished" and free.verified
    assert free.residuals["energy_share"] > 0.01
    assert free.stage1_cot == pytest.approx(gated.stage1_cot, rel=1e-9)  # the same stage 1
    assert free.cot < 0.6 * gated.cot  # measured 0.0153 against 0.0331
