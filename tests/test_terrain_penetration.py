"""The real terrain between the nodes: heel, toe and sole against the exact eq. 17."""
import dataclasses

import numpy as np
import pytest

from pipeline.compose import compose, load_terrain
from pipeline.terrain import segment_depth, stair_corners
from pipeline.verify import verify_trajectory


@pytest.fixture(scope="module")
def stairs():
    return load_terrain("stair_up")  # riser at x = w_front = 0.2 m, tread 0.08 m higher


def test_a_sole_under_a_stair_corner_penetrates_by_the_gap(stairs):
    (xb, zb), (xf, zf) = stair_corners(stairs)
    assert (xf, zf) == (stairs.stair_w_front, stairs.stair_height)
    # a sole spanning the riser's corner 1 cm below the upper tread, both ends in the air
    below = segment_depth(stairs, np.array([xf - 0.1, zf - 0.01]), np.array([xf + 0.1, zf - 0.01]))
    assert below == pytest.approx(0.01, abs=1e-9)
    # the same sole 1 cm above the corner: clear (its back end is above the lower tread)
    above = segment_depth(stairs, np.array([xf - 0.1, zf + 0.01]), np.array([xf + 0.1, zf + 0.01]))
    assert above == 0.0
    # a toe 5 mm inside the riser (below the upper tread, in front of the edge)
    toe = segment_depth(stairs, np.array([xf - 0.2, 0.0]), np.array([xf + 0.005, 0.0]))
    assert toe == pytest.approx(stairs.stair_height, abs=1e-9)


def test_the_smoothed_edge_is_not_the_exact_one(stairs):
    # a point on the smoothed profile 3 mm behind the edge is ~0.04 m below the exact tread
    from pipeline.terrain import exact_depth, ground_height

    from pipeline.config import StairShape

    smooth = dataclasses.replace(stairs, stair_shape=StairShape.smooth)  # default: envelope
    x = stairs.stair_w_front + 0.003
    z_smooth = ground_height(smooth, x)
    assert exact_depth(smooth, x, z_smooth) > 0.02
    assert exact_depth(stairs, x, ground_height(stairs, x)) < 1e-4


def test_a_gait_sunk_by_1_cm_fails_and_the_verified_gait_passes(first_verified):
    res, _ = first_verified
    cfg = compose(["nodes=[7,7,7,3]", "verify.penetration=0.002"])
    clean = verify_trajectory(cfg, res.trajectory)
    assert clean.residuals["terrain_penetration"] < 1e-4
    assert "terrain_penetration" not in clean.failed_families
    sunk = dict(res.trajectory, q=res.trajectory["q"].copy())
    sunk["q"][:, 1] -= 0.01  # the whole gait 1 cm lower: every stance foot 1 cm deep
    bad = verify_trajectory(cfg, sunk)
    assert bad.residuals["terrain_penetration"] == pytest.approx(0.01, abs=2e-4)
    assert "terrain_penetration" in bad.failed_families


def test_with_an_infinite_tolerance_penetration_is_measured_not_gating(first_verified):
    res, _ = first_verified
    cfg = compose(["nodes=[7,7,7,3]", "verify.penetration=inf"])
    assert compose([]).verify.penetration == 0.002  # the default gates at 2 mm
    sunk = dict(res.trajectory, q=res.trajectory["q"].copy())
    sunk["q"][:, 1] -= 0.01
    out = verify_trajectory(cfg, sunk)
    assert out.residuals["terrain_penetration"] > 0.009
    assert "terrain_penetration" not in out.failed_families


def test_the_envelope_is_never_below_the_exact_stair(stairs):
    from pipeline.config import StairShape
    from pipeline.terrain import exact_depth, ground_height

    for h in (stairs.stair_height, -0.1):  # ascent and descent
        env = dataclasses.replace(stairs, stair_height=h, stair_shape=StairShape.envelope)
        x = np.linspace(-0.8, 0.8, 32001)
        assert exact_depth(env, x, ground_height(env, x)).max() < 5e-5  # m
        far = (np.abs(x - env.stair_w_back) > 0.12) & (np.abs(x - env.stair_w_front) > 0.12)
        smooth = dataclasses.replace(env, stair_shape=StairShape.smooth)
        assert np.allclose(ground_height(env, x[far]), ground_height(smooth, x[far]), atol=1e-6)
