"""Terrain Phi (eq. 16-17), Hermite-Simpson (eq. 3) and Simpson weights (eq. 10)."""
import math

import casadi as ca
import numpy as np
import pytest

from pipeline.collocation import (hermite, hs_defects, interval_defects, node_state,
                                  simpson_weights)
from pipeline.config import StairShape, TerrainConfig
from pipeline.compose import compose
from pipeline.terrain import contact_frame, periodic_shift, phi, phi_numpy


def _both(cfg, px, pz):
    x, z = ca.SX.sym("x"), ca.SX.sym("z")
    f = ca.Function("phi", [x, z], [phi(cfg, x, z)])
    return float(f(px, pz)), float(phi_numpy(cfg, px, pz))


@pytest.mark.parametrize("name, point, expected", [
    ("flat", (0.7, 0.05), 0.05),
    ("ramp_up_0.1", (1.0, 0.0), -math.tan(0.1)),
    ("ramp_up_0.1", (1.0, math.tan(0.1)), 0.0),
    ("ramp_down_0.2", (0.5, 0.0), 0.5 * math.tan(0.2)),
    ("stair_up", (0.0, 0.0), 0.0),  # stance tread
    ("stair_up", (0.45, 0.08), 0.0),  # next tread, one riser up
    ("stair_up", (-0.5, -0.08), 0.0),  # previous tread
    ("stair_down", (0.45, -0.1), 0.0),
    ("stair_down", (0.45, 0.0), 0.1),
])
def test_phi_values(name, point, expected):
    cfg = compose([f"terrain={name}"]).terrain
    cas, num = _both(cfg, *point)
    assert cas == pytest.approx(expected, abs=1e-9)
    assert num == pytest.approx(expected, abs=1e-9)


def test_exact_and_smoothed_stairs():
    base = TerrainConfig(**{**compose(["terrain=stair_up"]).terrain.__dict__,
                            "stair_shape": StairShape.smooth})  # the default is the envelope
    exact = TerrainConfig(**{**base.__dict__, "stair_shape": StairShape.exact})
    # eq. 17 exactly: -h behind w_back, 0 between, +h in front of w_front
    assert _both(exact, 0.25, 0.0)[0] == pytest.approx(-0.08)
    assert _both(exact, 0.15, 0.0)[0] == pytest.approx(0.0)
    assert _both(exact, -0.35, 0.0)[0] == pytest.approx(0.08)
    # the smoothed edge is halfway at the edge and within 1e-6 m of eq. 17 at 15 widths
    s = base.stair_smoothing
    assert _both(base, base.stair_w_front, 0.0)[1] == pytest.approx(-0.04, abs=1e-12)
    for x in (base.stair_w_front + 15 * s, base.stair_w_front - 15 * s, 0.0):
        assert abs(_both(base, x, 0.0)[1] - _both(exact, x, 0.0)[1]) < 1e-6


def test_contact_frame_and_shift():
    ramp = compose(["terrain=ramp_up_0.2"]).terrain
    from pipeline.config import FrictionFrame
    t, n = contact_frame(ramp, FrictionFrame.terrain)
    assert t @ n == pytest.approx(0.0)
    assert n[1] == pytest.approx(math.cos(0.2))
    assert periodic_shift(ramp) == (pytest.approx(math.tan(0.2)), 0.0)
    assert periodic_shift(compose(["terrain=stair_down"]).terrain) == (0.0, -0.1)
    assert contact_frame(ramp, FrictionFrame.world)[1].tolist() == [0.0, 1.0]


def test_hermite_simpson_defects_vanish_for_cubics():
    """Eq. 3 is exact for cubic q (so qdot quadratic, qddot linear ... x = [q, qdot])."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        c = rng.normal(size=(4, 3))  # three cubic trajectories q(t) = sum c_i t^i
        t0, h = rng.uniform(-1, 1), rng.uniform(0.01, 0.5)
        ts = [t0, t0 + h / 2, t0 + h]
        q = lambda t: c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3
        dq = lambda t: c[1] + 2 * c[2] * t + 3 * c[3] * t**2
        mid, end = hs_defects(*[q(t) for t in ts], *[dq(t) for t in ts], h)
        assert np.max(np.abs(mid)) < 1e-12 and np.max(np.abs(end)) < 1e-12
        # ... and a quartic is not integrated exactly: the defect is able to fail
        q4 = lambda t: q(t) + t**4
        dq4 = lambda t: dq(t) + 4 * t**3
        mid4, _ = hs_defects(*[q4(t) for t in ts], *[dq4(t) for t in ts], h)
        assert np.max(np.abs(mid4)) > 1e-6 * h**4
        # the Hermite interpolant reproduces the cubic between the nodes
        val, der = hermite(q(ts[0]), q(ts[2]), dq(ts[0]), dq(ts[2]), h, [0.3])
        assert np.allclose(val[0], q(t0 + 0.3 * h)) and np.allclose(der[0], dq(t0 + 0.3 * h))


def test_interval_defects_are_hs_defects_on_node_arrays():
    """The numpy helper the verifier uses is eq. 3 on stacked [nodes x nq] arrays."""
    rng = np.random.default_rng(1)
    q, dq, ddq = (rng.normal(size=(5, 3)) for _ in range(3))
    x, f = node_state(q, dq, ddq, 2)
    assert np.array_equal(x, np.r_[q[2], dq[2]]) and np.array_equal(f, np.r_[dq[2], ddq[2]])
    mid, end = interval_defects(q, dq, ddq, 2, 3, 4, 0.03)
    ref = hs_defects(*(np.r_[q[k], dq[k]] for k in (2, 3, 4)),
                     *(np.r_[dq[k], ddq[k]] for k in (2, 3, 4)), 0.03)
    assert np.array_equal(mid, ref[0]) and np.array_equal(end, ref[1])


def test_simpson_weights():
    w = simpson_weights(5, 0.1)
    assert np.allclose(w, [0.1 / 6, 0.2 / 3, 0.1 / 3, 0.2 / 3, 0.1 / 6])
    assert simpson_weights(21, 0.03).sum() == pytest.approx(10 * 0.03)
    f = lambda t: 3 * t**3 - t + 2  # Simpson is exact for cubics
    t = np.linspace(0, 1, 21)
    assert simpson_weights(21, 0.1) @ f(t) == pytest.approx(0.75 - 0.5 + 2)
    with pytest.raises(ValueError):
        simpson_weights(4, 0.1)
