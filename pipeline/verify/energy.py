"""The energy audit (eq. 1 integrated) and the integrated cost of transport (eq. 9-11).

On the collocation interpolants (Hermite q, qdot and quadratic u: what eq. 3 collocates),
the work of the actuators and of the contact forces over a domain must equal the change
of its total energy T + V; impacts may only remove kinetic energy (eq. 7).
"""
from __future__ import annotations

from typing import List, NamedTuple, Tuple

import numpy as np

from pipeline.collocation import hermite, quadratic
from pipeline.schedule import HSInterval
from pipeline.verify.context import VerifyContext


class EnergyAudit(NamedTuple):
    """``work`` actuator work per domain (J); ``abs_work`` sum of |u qdot| dt over the step
    (J, the COT's numerator, eq. 9) with qdot the derivative of the position cubic;
    ``abs_work_velocity`` the same with qdot the velocity cubic (through qdot and qddot: the
    other interpolant Hermite-Simpson defines, equal at the nodes); ``residual`` sum over
    domains of |Delta(T + V) - actuator work - contact work| (J)."""

    work: List[float]
    abs_work: float
    residual: float
    abs_work_velocity: float


def _interval_work(ctx: VerifyContext, iv: HSInterval,
                   tau: np.ndarray) -> Tuple[float, float, float, float]:
    """(actuator work, absolute actuator work on the position cubic's derivative, contact
    work, absolute actuator work on the velocity cubic) on one interval, J."""
    act = list(ctx.geom.actuated)
    q, dq, ddq, u, dt = ctx.q, ctx.dq, ctx.ddq, ctx.u, ctx.dt[iv.n]
    _, dq_t = hermite(q[iv.k0], q[iv.k1], dq[iv.k0], dq[iv.k1], dt, tau)
    dq_v, _ = hermite(dq[iv.k0], dq[iv.k1], ddq[iv.k0], ddq[iv.k1], dt, tau)
    u_t = quadratic(u[iv.k0], u[iv.km], u[iv.k1], tau)
    power = u_t * dq_t[:, act]
    h = dt / (tau.size - 1)
    work = np.trapezoid(power.sum(axis=1), dx=h)
    abs_work = np.trapezoid(np.abs(power).sum(axis=1), dx=h)
    abs_work_v = np.trapezoid(np.abs(u_t * dq_v[:, act]).sum(axis=1), dx=h)
    # contact forces on (almost) stationary points: Simpson on the three nodes
    cw = [np.sum(ctx.nodes[k].force * ctx.nodes[k].vel) for k in (iv.k0, iv.km, iv.k1)]
    return work, abs_work, dt / 6 * (cw[0] + 4 * cw[1] + cw[2]), abs_work_v


def energy_audit(ctx: VerifyContext) -> EnergyAudit:
    """Work and energy balance of every domain (see :class:`EnergyAudit`)."""
    sched = ctx.sched
    tau = np.linspace(0.0, 1.0, ctx.cfg.verify.interpolation_points + 1)
    work = [0.0] * sched.n_domains
    contact_work = [0.0] * sched.n_domains
    abs_work = abs_work_v = 0.0
    for iv in sched.intervals:
        w, a, c, av = _interval_work(ctx, iv, tau)
        work[iv.n] += w
        abs_work += a
        abs_work_v += av
        contact_work[iv.n] += c
    residual = 0.0
    for n in range(sched.n_domains):
        nodes = sched.domain_nodes(n)
        first, last = nodes.start, nodes.stop - 1
        T0, V0 = ctx.npm.energy(ctx.q[first], ctx.dq[first])
        T1, V1 = ctx.npm.energy(ctx.q[last], ctx.dq[last])
        residual += abs((T1 + V1) - (T0 + V0) - work[n] - contact_work[n])
    return EnergyAudit(work, abs_work, residual, abs_work_v)


def check_energy(ctx: VerifyContext) -> List[float]:
    """Energy balance per unit m g d (eq. 1 integrated), and impacts creating no energy (eq. 7)."""
    impact_gain = [max(0.0, b.T_post - b.T_pre) for b in ctx.boundaries]
    return [energy_audit(ctx).residual / ctx.energy_scale, max(impact_gain) / ctx.energy_scale]


def check_energy_share(ctx: VerifyContext) -> List[float]:
    """The energy audit's residual as a fraction of the step's |work| (the COT's numerator):
    a COT is only as accurate as the energy balance of its gait (eq. 1 integrated)."""
    audit = energy_audit(ctx)
    return [audit.residual / max(audit.abs_work, 1e-12)]
