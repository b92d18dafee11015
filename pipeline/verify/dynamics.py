"""Checks of the equations of motion (eq. 1, 4), the collocation (eq. 3) and the bounds.

Each check returns the list of its residuals (>= 0 violations, in the units of the rows it
re-checks); :func:`pipeline.verify.verify_trajectory` keeps the worst.
"""
from __future__ import annotations

from typing import List

import numpy as np

from pipeline.collocation import interval_defects
from pipeline.terrain import torso_pitch_limit
from pipeline.verify.context import VerifyContext


def check_dynamics(ctx: VerifyContext) -> List[float]:
    """NLP rows ``dynamics`` (eq. 1 / 4, first line): |D qddot + h - B u - J^T F| per node.

    h = C qdot + G; residuals in N m (joints) or N (the floating base).
    """
    out = []
    for j, node in enumerate(ctx.nodes):
        D, h = ctx.npm.dynamics(ctx.q[j], ctx.dq[j])
        gen = ctx.npm.B @ ctx.u[j] + np.einsum("cij,ci->j", node.J, node.force)
        out.append(np.max(np.abs(D @ ctx.ddq[j] + h - gen)))
    return out


def check_collocation(ctx: VerifyContext) -> List[float]:
    """NLP rows ``collocation_mid`` and ``collocation_end`` (eq. 3): worst defect per interval."""
    out = []
    for iv in ctx.sched.intervals:
        mid, end = interval_defects(ctx.q, ctx.dq, ctx.ddq, iv.k0, iv.km, iv.k1, ctx.dt[iv.n])
        out.append(max(np.max(np.abs(mid)), np.max(np.abs(end))))
    return out


def check_limits(ctx: VerifyContext) -> List[float]:
    """Variable bounds (Sec. V-A): torques, joint ranges, |torso pitch|, dt (per interval or
    per domain duration), and the torque rate between the nodes of a domain (as the torque
    change over a node spacing beyond the limit, N m); violations >= 0."""
    geom, f, q = ctx.geom, ctx.cfg.terrain_formulation, ctx.q
    dt_lo, dt_hi = ctx.sched.dt_bounds(f)
    act = list(geom.actuated)
    pitch = torso_pitch_limit(ctx.cfg.terrain, f.torso_pitch)
    out = [np.max(np.abs(ctx.u) - geom.torque_limit[None, :]),
           np.max(q[:, act] - geom.q_upper[act]),
           np.max(geom.q_lower[act] - q[:, act]),
           np.max(np.abs(q[:, 2])) - pitch,
           max(np.max(ctx.dt - dt_hi), np.max(dt_lo - ctx.dt)),
           _torque_rate_excess(ctx)]
    return [max(0.0, v) for v in out]


def _torque_rate_excess(ctx: VerifyContext) -> float:
    """max over node pairs of a domain of |u_j+1 - u_j| - limit dt_n / 2 (N m; 0 if none)."""
    limit = ctx.geom.torque_rate_limit
    if limit is None:
        return 0.0
    worst = 0.0
    for n in range(ctx.sched.n_domains):
        du = np.abs(np.diff(ctx.u[ctx.sched.domain_nodes(n)], axis=0))
        worst = max(worst, float(np.max(du - limit[None, :] * 0.5 * ctx.dt[n])))
    return worst
