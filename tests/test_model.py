"""Our dynamics (CasADi and numpy) against Pinocchio on the exported URDF."""
import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from pipeline.compose import compose
from pipeline.model import build_model
from pipeline.npmodel import NumpyModel
from pipeline.robot import build_geometry, urdf

N_STATES = 120


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    cfg = compose([])
    geom = build_geometry(cfg.robot)
    path = tmp_path_factory.mktemp("urdf") / "robot.urdf"
    path.write_text(urdf(geom))
    pmodel = pin.buildModelFromUrdf(str(path))
    return geom, build_model(geom), NumpyModel(geom), pmodel


def _pin_index(geom, pmodel):
    """q index in Pinocchio for each of our coordinates (joint order may differ)."""
    idx = []
    for name in geom.coord_names:
        jid = pmodel.getJointId(name)
        assert jid < pmodel.njoints, f"joint {name} missing in the URDF"
        idx.append(pmodel.joints[jid].idx_q)
    return np.array(idx)


def _random_states(geom, n, seed=7):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.0, 1.0, size=(n, geom.nq))
    q[:, :2] = rng.uniform(-2.0, 2.0, size=(n, 2))
    dq = rng.uniform(-3.0, 3.0, size=(n, geom.nq))
    return q, dq


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


def test_urdf_mass_matches_config(models):
    geom, _, _, pmodel = models
    total = sum(i.mass for i in pmodel.inertias)
    assert total == pytest.approx(33.4, rel=1e-6)
    assert pmodel.nq == geom.nq == 9


def test_mass_matrix_and_bias_against_pinocchio(models):
    geom, model, npm, pmodel = models
    data = pmodel.createData()
    idx = _pin_index(geom, pmodel)
    worst_D = worst_h = worst_np = 0.0
    for q, dq in zip(*_random_states(geom, N_STATES)):
        qp = np.zeros(pmodel.nq)
        vp = np.zeros(pmodel.nv)
        qp[idx] = q
        vp[idx] = dq
        Dp = pin.crba(pmodel, data, qp)
        Dp = np.triu(Dp) + np.triu(Dp, 1).T
        hp = pin.rnea(pmodel, data, qp, vp, np.zeros(pmodel.nv))
        D, h = (np.array(x) for x in model.dynamics(q, dq))
        worst_D = max(worst_D, _rel(D, Dp[np.ix_(idx, idx)]))
        worst_h = max(worst_h, _rel(h.ravel(), hp[idx]))
        Dn, hn = npm.dynamics(q, dq)
        worst_np = max(worst_np, _rel(Dn, D), _rel(hn, h.ravel()))
    assert worst_D < 1e-9
    assert worst_h < 1e-9
    assert worst_np < 1e-9


def test_contact_jacobians_against_pinocchio(models):
    geom, model, npm, pmodel = models
    data = pmodel.createData()
    idx = _pin_index(geom, pmodel)
    worst = 0.0
    for q, dq in zip(*_random_states(geom, N_STATES, seed=11)):
        qp = np.zeros(pmodel.nq)
        vp = np.zeros(pmodel.nv)
        qp[idx] = q
        vp[idx] = dq
        pin.forwardKinematics(pmodel, data, qp, vp, np.zeros(pmodel.nv))
        pin.computeJointJacobians(pmodel, data, qp)
        pin.updateFramePlacements(pmodel, data)
        p, J, jdot = (np.array(x) for x in model.contacts(q, dq))
        pn, Jn, jdn = npm.contacts(q, dq)
        for i, c in enumerate(geom.contacts):
            fid = pmodel.getFrameId(c.name)
            pos = data.oMf[fid].translation[[0, 2]]
            Jp = pin.getFrameJacobian(pmodel, data, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2]][:, idx]
            acc = pin.getFrameClassicalAcceleration(pmodel, data, fid,
                                                    pin.LOCAL_WORLD_ALIGNED).linear[[0, 2]]
            worst = max(worst, _rel(p[:, i], pos), _rel(J[2 * i:2 * i + 2], Jp),
                        _rel(jdot[2 * i:2 * i + 2].ravel(), acc),
                        _rel(pn[i], pos), _rel(Jn[i], Jp), _rel(jdn[i], acc))
    assert worst < 1e-9


def test_gravity_and_energy_consistency(models):
    """G = dV/dq: the potential energy of a raised robot grows by m g dz."""
    geom, model, npm, _ = models
    q = np.zeros(geom.nq)
    T0, V0 = (float(x) for x in model.energy(q, np.zeros(geom.nq)))
    q[1] = 0.1
    _, V1 = (float(x) for x in model.energy(q, np.zeros(geom.nq)))
    assert V1 - V0 == pytest.approx(geom.mass * geom.gravity * 0.1, rel=1e-12)
    assert T0 == 0.0
