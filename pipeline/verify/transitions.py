"""Checks of the domain boundaries: impacts (eq. 2, 7), continuity and periodicity (eq. 8).

Every boundary is one :class:`pipeline.schedule.Transition` (global nodes ``pre`` and
``post``); the boundary into the first domain is the periodic wrap, where the
pre-boundary state is relabelled by R (legs swapped) and shifted by the step.
"""
from __future__ import annotations

from typing import List

import numpy as np

from pipeline.enums import ContactMode
from pipeline.terrain import periodic_shift
from pipeline.verify.context import VerifyContext


def _impulse(ctx: VerifyContext, i: int, n: int) -> np.ndarray:
    """Impulse (x, z) of contact i into domain n, N s."""
    return ctx.imp_t[i, n] * ctx.tangent + ctx.imp_n[i, n] * ctx.normal


def check_impact_momentum(ctx: VerifyContext) -> List[float]:
    """NLP rows ``impact_momentum`` (eq. 2, 7): |D(q+) (qdot+ - qdot-) - J^T Lambda|, N m s.

    At every boundary; a continuous one (no impact) has Lambda = 0 and qdot+ = qdot-.
    """
    out = []
    for b in ctx.boundaries:
        n, post = b.transition.post_domain, b.transition.post
        imp = np.zeros(ctx.geom.nq)
        for i in range(len(ctx.contacts)):
            imp += b.J[ctx.c_model[i]].T @ _impulse(ctx, i, n)
        out.append(np.max(np.abs(b.D @ (ctx.dq[post] - b.dq_pre) - imp)))
    return out


def check_impact_impulse(ctx: VerifyContext) -> List[float]:
    """Impulse bounds (eq. 7): Lambda_n >= 0, and Lambda = 0 for contacts not active after, N s."""
    out = []
    for n in range(ctx.sched.n_domains):
        for i, c in enumerate(ctx.contacts):
            out.append(max(0.0, -ctx.imp_n[i, n]))
            if ctx.sched.domain_mode(n, c) is not ContactMode.active:
                out.append(float(np.max(np.abs(_impulse(ctx, i, n)))))
    return out


def check_impulse_friction(ctx: VerifyContext) -> List[float]:
    """NLP rows ``impulse_friction``: |Lambda_t| - mu Lambda_n <= 0 for every impulse
    (the rigid impact's friction cone, terrain frame), N s."""
    mu = ctx.cfg.terrain.friction
    return [max(0.0, abs(ctx.imp_t[i, n]) - mu * ctx.imp_n[i, n])
            for n in range(ctx.sched.n_domains) for i in range(len(ctx.contacts))]


def impulse_friction_ratio(ctx: VerifyContext) -> float:
    """The largest |Lambda_t| / (mu Lambda_n) over the impulses with Lambda_n > 1e-6 N s
    (0 without impacts; > 1: the foot slides during the impact)."""
    mu, out = ctx.cfg.terrain.friction, 0.0
    for n in range(ctx.sched.n_domains):
        for i in range(len(ctx.contacts)):
            if ctx.imp_n[i, n] > 1e-6:
                out = max(out, abs(ctx.imp_t[i, n]) / (mu * ctx.imp_n[i, n]))
    return out


def check_boundary_continuity(ctx: VerifyContext) -> List[float]:
    """NLP rows ``boundary_q``: |q+ - q-| at every boundary inside the step (rad or m)."""
    return [np.max(np.abs(ctx.q[tr.post] - ctx.q[tr.pre]))
            for tr in ctx.sched.transitions if not tr.periodic]


def check_periodicity(ctx: VerifyContext) -> List[float]:
    """NLP rows ``periodic_q``, ``periodic_shift``, ``periodic_travel`` (eq. 8).

    The relabelled end pose equals the start pose (but for x, z); the vertical shift
    follows the terrain; the travel is one tread on stairs, else at least d_min (m).
    """
    q, terr = ctx.q, ctx.cfg.terrain
    perm = ctx.geom.relabel_permutation(ctx.sched.leg_relabel)
    out = [np.max(np.abs(q[tr.post][2:] - q[tr.pre][perm][2:]))
           for tr in ctx.sched.transitions if tr.periodic]
    slope_rate, dz_fixed = periodic_shift(terr)
    shift = (q[-1, 1] - q[0, 1]) - slope_rate * (q[-1, 0] - q[0, 0]) - dz_fixed
    out.append(abs(shift))
    if terr.is_stairs:
        out.append(abs(ctx.travel - terr.tread))
    else:
        out.append(max(0.0, ctx.cfg.terrain_formulation.d_min - ctx.travel))
    return out


def impact_loss(ctx: VerifyContext) -> float:
    """Kinetic energy the impacts dissipate over the step, sum of T- - T+ (J)."""
    loss = 0.0
    for b in ctx.boundaries:
        loss += b.T_pre - b.T_post
    return loss
