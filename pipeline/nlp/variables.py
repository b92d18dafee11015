"""The decision variables of eq. 12 with their bounds and scaling, in the order of pipeline.names.

Every node carries the same variables; an active contact differs from an inactive one or a
guard only by the bounds read from :meth:`pipeline.schedule.ContactSchedule.node_bounds`
(eq. 13-15) and :meth:`~pipeline.schedule.ContactSchedule.impulse_bounds` (eq. 7).
"""
from __future__ import annotations

import math
from typing import Callable, Dict, Tuple

import numpy as np

from pipeline.names import VARIABLES
from pipeline.nlp.builder import Builder
from pipeline.nlp.context import Context
from pipeline.terrain import torso_pitch_limit

INF = math.inf
Bounds = Tuple[object, object]


def _q(ctx: Context) -> Bounds:
    """Joint limits; the base x, z within +-5 m; the torso pitch bound of Sec. V-A."""
    geom = ctx.geom
    pitch = torso_pitch_limit(ctx.terrain, ctx.f.torso_pitch)
    q_lb, q_ub = geom.q_lower.copy(), geom.q_upper.copy()
    q_lb[:2], q_ub[:2] = -5.0, 5.0
    q_lb[2], q_ub[2] = -pitch, pitch
    return q_lb[:, None], q_ub[:, None]


def _dq(ctx: Context) -> Bounds:
    """Joint velocity limit; the base and torso rates within 5 m/s, 5 rad/s."""
    dq_lim = np.full(ctx.geom.nq, ctx.geom.joint_velocity)
    dq_lim[:3] = [5.0, 5.0, 5.0]
    return -dq_lim[:, None], dq_lim[:, None]


def _u(ctx: Context) -> Bounds:
    return -ctx.geom.torque_limit[:, None], ctx.geom.torque_limit[:, None]


def _contact(attr: str) -> Callable[[Context], Bounds]:
    """Bounds of a contact variable per node from the schedule (eq. 13-15)."""
    return lambda ctx: (ctx.contact_bounds(attr, 0), ctx.contact_bounds(attr, 1))


def _impulse(attr: str) -> Callable[[Context], Bounds]:
    """Bounds of an impulse per boundary from the schedule (eq. 7)."""
    return lambda ctx: (ctx.impulse_bound(attr, 0), ctx.impulse_bound(attr, 1))


def _step(ctx: Context) -> Bounds:
    # The step length d is a variable so that its bound d >= d_min (eq. 8) holds at every
    # IPOPT iterate: the COT's 1/d (eq. 11) is never singular or negative on the way.
    terrain = ctx.terrain
    if terrain.is_stairs:
        return terrain.tread, terrain.tread
    return ctx.f.d_min, INF


def _node_power(ctx: Context) -> Bounds:
    # with the Gauss-point quadrature the node slacks carry no cost: fixed at 0 (their rows
    # are freed), so the variables and rows stay and only bounds change
    return (0.0, 0.0) if ctx.f.cot_quadrature_points > 0 else (0.0, INF)


BOUNDS: Dict[str, Callable[[Context], Bounds]] = {
    "q": _q, "dq": _dq, "ddq": lambda ctx: (-INF, INF), "u": _u,
    "lam_n": _contact("lam_n"), "lam_tm": _contact("lam_t"), "lam_tp": _contact("lam_t"),
    "gam_t": _contact("gam_t"), "gam_n": _contact("gam_n"),
    "pow_pos": lambda ctx: _node_power(ctx), "pow_neg": lambda ctx: _node_power(ctx),
    "qpow_pos": lambda ctx: (0.0, INF), "qpow_neg": lambda ctx: (0.0, INF),
    "imp_t": _impulse("imp_t"), "imp_n": _impulse("imp_n"),
    "dt": lambda ctx: tuple(v[None, :] for v in ctx.schedule.dt_bounds(ctx.f)), "step": _step,
}


def add_variables(b: Builder, ctx: Context) -> None:
    """Register every block of :data:`pipeline.names.VARIABLES` and fix the layout of x.

    Scaling: with ``formulation.scale_variables`` the NLP's variables are x / typical, so
    that forces (~m g), torques (~tens of N m), accelerations and time steps (~0.01 s) are
    all O(1) for IPOPT.
    """
    weight = ctx.geom.weight
    for block in VARIABLES:
        lb, ub = BOUNDS[block.name](ctx)
        scale = block.typical(weight) if ctx.f.scale_variables else 1.0
        b.variable(block.name, block.shape(ctx.dims), lb, ub, scale, ctx.row_names(block.rows))
    b.fix_layout()
