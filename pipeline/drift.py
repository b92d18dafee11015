"""Collocation accuracy: re-integrate each domain of an optimized step and measure the drift.

Within domain n the state x = (q, qdot) starts at the domain's first node and follows
eq. 1 with the optimized inputs u(t) (the quadratic Hermite-Simpson interpolant) while the
domain's active contacts stay fixed (eq. 4 with Baumgarte stabilisation, so that the
integrator itself does not drift off the constraint):

    [ D   -Jc^T ] [ qddot ]   [ B u - h                                   ]
    [ Jc    0   ] [ F     ] = [ -Jdot qdot - 2 w Jc qdot - w^2 (p - p_0) ]

with h = C qdot + G (eq. 1), solved in the least-squares sense (a flat foot has two
contacts on one rigid body, so the rows are redundant). ``scipy.integrate.solve_ivp``
(DOP853, tight tolerances) integrates interval by interval (length dt), where u is
smooth. Two numbers per domain:

* the *local* error: each interval integrated from its own first node, compared at its last
  node -- the Hermite-Simpson truncation error, i.e. how well the collocated trajectory
  solves eq. 1 with its own inputs. This is what is flagged.
* the *domain-end drift*: one integration through the whole domain from its first node.
  Open-loop torques on a crouched, partly underactuated biped are unstable (the toe-only
  heel-off domain amplifies a 1e-5 rad local error to ~1 rad in 0.4 s), so this number
  says how fast errors grow without feedback, not how accurate the collocation is; it is
  reported, not flagged.

The dynamics are our independent numpy model (:mod:`pipeline.npmodel`), not the NLP's.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy as np

from pipeline.collocation import quadratic
from pipeline.enums import ContactMode
from pipeline.npmodel import NumpyModel
from pipeline.robot import RobotGeometry
from pipeline.schedule import ContactSchedule

BAUMGARTE_W = 20.0  # rad/s: constraint stabilisation of the integration (not of the gait)


@dataclass
class DomainDrift:
    domain: int
    name: str
    duration: float  # s
    local_q: float  # max over intervals of the one-interval error in q (rad or m)
    local_dq: float  # same for qdot (rad/s or m/s)
    worst_q: str  # coordinate with the largest local_q
    drift_q: float  # max |q_integrated - q_optimized| at the domain's end (rad or m)
    drift_dq: float  # same for qdot (rad/s or m/s)
    constraint: float  # max |p - p_0| of the active contacts, chained integration, m


@dataclass
class DriftReport:
    domains: List[DomainDrift]
    flagged: bool  # some domain's local error above the tolerances
    tol_q: float
    tol_dq: float

    @property
    def max_q(self) -> float:
        return max(d.local_q for d in self.domains)

    @property
    def max_dq(self) -> float:
        return max(d.local_dq for d in self.domains)

    def as_columns(self) -> Dict[str, float]:
        out: Dict[str, float] = {"local_max_q": self.max_q, "local_max_dq": self.max_dq,
                                 "drift_flagged": bool(self.flagged)}
        for d in self.domains:
            out[f"local_q_{d.name}"] = d.local_q
            out[f"local_dq_{d.name}"] = d.local_dq
            out[f"drift_q_{d.name}"] = d.drift_q
            out[f"drift_dq_{d.name}"] = d.drift_dq
        return out


class ContactDynamics:
    """Eq. 1 with the active contacts held where they are (eq. 4, Baumgarte-stabilised).

    Parameters
    ----------
    nm : NumpyModel
        The independent model.
    active : list of int
        Rows of the model's contact arrays that stay on the ground (may be empty).
    """

    def __init__(self, nm: NumpyModel, active: List[int]):
        self.nm = nm
        self.active = active

    def anchor(self, q: np.ndarray, dq: np.ndarray) -> Optional[np.ndarray]:
        """Where the active contacts are at (q, qdot) (m), or None without contacts."""
        return self.nm.contacts(q, dq)[0][self.active] if self.active else None

    def rhs(self, t: float, y: np.ndarray, u0, um, u1, dt: float, anchor) -> np.ndarray:
        """d/dt [q, qdot] at time t (s) into an interval of length dt, u on its quadratic."""
        nq = self.nm.nq
        q, dq = y[:nq], y[nq:]
        u = quadratic(u0, um, u1, [t / dt])[0]
        D, h = self.nm.dynamics(q, dq)
        rhs_dyn = self.nm.B @ u - h
        if not self.active:
            return np.concatenate([dq, np.linalg.solve(D, rhs_dyn)])
        p, J, jd = self.nm.contacts(q, dq)
        Jc = J[self.active].reshape(-1, nq)
        err = (p[self.active] - anchor).reshape(-1)
        acc = -jd[self.active].reshape(-1) - 2 * BAUMGARTE_W * (Jc @ dq) \
            - BAUMGARTE_W ** 2 * err
        m = Jc.shape[0]
        K = np.block([[D, -Jc.T], [Jc, np.zeros((m, m))]])
        sol = np.linalg.lstsq(K, np.concatenate([rhs_dyn, acc]), rcond=None)[0]
        return np.concatenate([dq, sol[:nq]])

    def integrate(self, y0: np.ndarray, u_nodes, dt: float, anchor, rtol: float) -> np.ndarray:
        """[q, qdot] after one interval of length dt (s) from y0 (DOP853)."""
        from scipy.integrate import solve_ivp

        res = solve_ivp(self.rhs, (0.0, dt), y0, method="DOP853", rtol=rtol,
                        atol=rtol * 1e-2, args=(*u_nodes, dt, anchor))
        return res.y[:, -1]


def domain_drift(geom: RobotGeometry, schedule: ContactSchedule, traj: Dict[str, np.ndarray],
                 n: int, rtol: float) -> DomainDrift:
    """Local error and domain-end drift of domain n of ``traj`` (see the module docstring)."""
    nm = NumpyModel(geom)
    nq = geom.nq
    index = {c.name: i for i, c in enumerate(geom.contacts)}
    q, dq, u = traj["q"], traj["dq"], traj["u"]
    dt = np.asarray(traj["dt"], dtype=float).ravel()[n]
    model = ContactDynamics(nm, [index[c] for c in schedule.contacts
                                 if schedule.domain_mode(n, c) is ContactMode.active])
    nodes = schedule.domain_nodes(n)
    first, last = nodes.start, nodes.stop - 1
    x = np.concatenate([q[first], dq[first]])
    p0 = model.anchor(q[first], dq[first])
    worst_c, local_q, local_dq = 0.0, np.zeros(nq), np.zeros(nq)
    for iv in (iv for iv in schedule.intervals if iv.n == n):
        u_nodes = (u[iv.k0], u[iv.km], u[iv.k1])
        # local: from the optimized node k0, anchored where its contacts are
        y_loc = model.integrate(np.concatenate([q[iv.k0], dq[iv.k0]]), u_nodes, dt,
                                model.anchor(q[iv.k0], dq[iv.k0]), rtol)
        local_q = np.maximum(local_q, np.abs(y_loc[:nq] - q[iv.k1]))
        local_dq = np.maximum(local_dq, np.abs(y_loc[nq:] - dq[iv.k1]))
        # domain-end drift: chained from the domain's first node
        x = model.integrate(x, u_nodes, dt, p0, rtol)
        if model.active:
            worst_c = max(worst_c, float(np.abs(model.anchor(x[:nq], x[nq:]) - p0).max()))
    dom = schedule.domains[n]
    return DomainDrift(domain=n, name=dom.name, duration=dom.intervals * dt,
                       local_q=float(local_q.max()), local_dq=float(local_dq.max()),
                       worst_q=geom.coord_names[int(local_q.argmax())],
                       drift_q=float(np.abs(x[:nq] - q[last]).max()),
                       drift_dq=float(np.abs(x[nq:] - dq[last]).max()),
                       constraint=worst_c)


def collocation_drift(geom: RobotGeometry, schedule: ContactSchedule, traj: Dict[str, np.ndarray],
                      tol_q: float, tol_dq: float, rtol: float = 1e-9,
                      domains: Optional[Sequence[int]] = None) -> DriftReport:
    """Integrate every domain of ``traj`` (or only ``domains``) and report the drift (see
    the module docstring).

    ``tol_q`` (rad or m) and ``tol_dq`` (rad/s or m/s) flag the one-interval error; ``rtol``
    is the integrator's relative tolerance. Raises ValueError if ``traj`` is on another mesh.
    """
    schedule.require_mesh(traj)
    which = range(schedule.n_domains) if domains is None else domains
    out = [domain_drift(geom, schedule, traj, n, rtol) for n in which]
    flagged = any(d.local_q > tol_q or d.local_dq > tol_dq for d in out)
    return DriftReport(domains=out, flagged=flagged, tol_q=tol_q, tol_dq=tol_dq)
