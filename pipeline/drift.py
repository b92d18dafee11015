"""Collocation accuracy: re-integrate each domain of an optimized step and measure the drift.

Within domain n the state x = (q, qdot) starts at the domain's first node and follows
eq. 1 with the optimized inputs u(t) (the quadratic Hermite-Simpson interpolant) while the
domain's active contacts stay fixed (eq. 4 with Baumgarte stabilisation, so that the
integrator itself does not drift off the constraint):

    [ D   -Jc^T ] [ qddot ]   [ B u - h                                   ]
    [ Jc    0   ] [ F     ] = [ -Jdot qdot - 2 w Jc qdot - w^2 (p - p_0) ]

solved in the least-squares sense (a flat foot has two contacts on one rigid body, so the
rows are redundant). ``scipy.integrate.solve_ivp`` (DOP853, tight tolerances) integrates
interval by interval, where u is smooth. Two numbers per domain:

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
from typing import Dict, List

import numpy as np

from pipeline.collocation import quadratic
from pipeline.npmodel import NumpyModel
from pipeline.robot import RobotGeometry
from pipeline.schedule import ContactMode, ContactSchedule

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


def collocation_drift(geom: RobotGeometry, schedule: ContactSchedule, traj: Dict[str, np.ndarray],
                      tol_q: float, tol_dq: float, rtol: float = 1e-9) -> DriftReport:
    """Integrate every domain of ``traj`` and report the end-of-domain drift (see module)."""
    from scipy.integrate import solve_ivp

    nm = NumpyModel(geom)
    nq = geom.nq
    dts = np.asarray(traj["dt"], dtype=float).ravel()
    counts = schedule.node_counts
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
    index = {c.name: i for i, c in enumerate(geom.contacts)}
    q_all, dq_all, u_all = traj["q"], traj["dq"], traj["u"]
    out: List[DomainDrift] = []
    for n, dom in enumerate(schedule.domains):
        active = [index[c] for c in schedule.contacts
                  if schedule.domain_mode(n, c) is ContactMode.active]
        s, h = starts[n], dts[n]
        x = np.concatenate([q_all[s], dq_all[s]])
        p0 = nm.contacts(q_all[s], dq_all[s])[0][active] if active else None
        worst_c, local_q, local_dq = 0.0, np.zeros(nq), np.zeros(nq)
        for i in range(dom.intervals):
            k0 = s + 2 * i
            u0, um, u1 = u_all[k0], u_all[k0 + 1], u_all[k0 + 2]

            def rhs(t, y, u0=u0, um=um, u1=u1, anchor=None):
                q, dq = y[:nq], y[nq:]
                u = quadratic(u0, um, u1, [t / h])[0]
                D, hh = nm.dynamics(q, dq)
                rhs_dyn = nm.B @ u - hh
                if not active:
                    return np.concatenate([dq, np.linalg.solve(D, rhs_dyn)])
                p, J, jd = nm.contacts(q, dq)
                Jc = J[active].reshape(-1, nq)
                err = (p[active] - anchor).reshape(-1)
                acc = -jd[active].reshape(-1) - 2 * BAUMGARTE_W * (Jc @ dq) \
                    - BAUMGARTE_W ** 2 * err
                m = Jc.shape[0]
                K = np.block([[D, -Jc.T], [Jc, np.zeros((m, m))]])
                sol = np.linalg.lstsq(K, np.concatenate([rhs_dyn, acc]), rcond=None)[0]
                return np.concatenate([dq, sol[:nq]])

            def integrate(y0, anchor):
                res = solve_ivp(rhs, (0.0, h), y0, method="DOP853", rtol=rtol,
                                atol=rtol * 1e-2, args=(u0, um, u1, anchor))
                return res.y[:, -1]

            # local: from the optimized node k0, anchored where its contacts are
            y_node = np.concatenate([q_all[k0], dq_all[k0]])
            anchor = nm.contacts(q_all[k0], dq_all[k0])[0][active] if active else None
            y_loc = integrate(y_node, anchor)
            local_q = np.maximum(local_q, np.abs(y_loc[:nq] - q_all[k0 + 2]))
            local_dq = np.maximum(local_dq, np.abs(y_loc[nq:] - dq_all[k0 + 2]))
            # domain-end drift: chained from the domain's first node
            x = integrate(x, p0)
            if active:
                p = nm.contacts(x[:nq], x[nq:])[0][active]
                worst_c = max(worst_c, float(np.abs(p - p0).max()))
        end = s + counts[n] - 1
        out.append(DomainDrift(domain=n, name=dom.name, duration=dom.intervals * h,
                               local_q=float(local_q.max()), local_dq=float(local_dq.max()),
                               worst_q=geom.coord_names[int(local_q.argmax())],
                               drift_q=float(np.abs(x[:nq] - q_all[end]).max()),
                               drift_dq=float(np.abs(x[nq:] - dq_all[end]).max()),
                               constraint=worst_c))
    flagged = any(d.local_q > tol_q or d.local_dq > tol_dq for d in out)
    return DriftReport(domains=out, flagged=flagged, tol_q=tol_q, tol_dq=tol_dq)
