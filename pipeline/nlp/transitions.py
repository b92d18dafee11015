"""The boundaries between domains and the periodic step (eq. 2, 7, 8).

* ``boundary_q``: q continues across every boundary inside the step (eq. 2).
* ``periodic_q``: the first node equals the relabelled last node, R q (legs swapped), up
  to the base position (eq. 8).
* ``impact_momentum``: D(q+) (qdot+ - qdot-) = sum_i J_i(q+)^T dF_i at every boundary
  (eq. 7); where no contact is established the impulses are fixed to zero by their bounds,
  so the same row makes qdot continuous. D(q-) = D(q+) since q+ = q- (eq. 2).
* ``impulse_friction``: mu Lambda_n -+ Lambda_t >= 0 for every impulse (the rigid impact's
  friction cone, in the terrain's frame like the contact forces), with
  ``formulation.impulse_friction``; free rows otherwise.
* ``periodic_travel``, ``periodic_shift``: the step advances the COM by d and the base
  follows the terrain (eq. 8); ``speed``, ``step_time``, ``origin`` are formulation options.
"""
from __future__ import annotations

import math

import casadi as ca

from pipeline.nlp.builder import Builder, row_names
from pipeline.nlp.context import Context
from pipeline.terrain import periodic_shift

INF = math.inf


def impact_function(ctx: Context) -> ca.Function:
    """(q+, qdot+, qdot-, dF_t, dF_n) -> D(q+)(qdot+ - qdot-) - J(q+)^T dF (eq. 7), one SX function
    (so that every build has the row's exact sparsity)."""
    nq, nc = ctx.geom.nq, len(ctx.contacts)
    t_vec, n_vec = ca.DM(ctx.tangent), ca.DM(ctx.normal)
    q_post, dq_post = ca.SX.sym("q_post", nq), ca.SX.sym("dq_post", nq)
    dq_pre = ca.SX.sym("dq_pre", nq)
    imp_t, imp_n = ca.SX.sym("imp_t", nc), ca.SX.sym("imp_n", nc)
    D_post, _ = ctx.model.dynamics(q_post, dq_post)
    _, J_post, _ = ctx.model.contacts(q_post, dq_post)
    impulse = ca.SX.zeros(nq)
    for i, ci in enumerate(ctx.c_index):
        impulse += ca.mtimes(J_post[2 * ci:2 * ci + 2, :].T, t_vec * imp_t[i] + n_vec * imp_n[i])
    return ca.Function("impact_momentum", [q_post, dq_post, dq_pre, imp_t, imp_n],
                       [ca.mtimes(D_post, dq_post - dq_pre) - impulse])


def add_boundaries(b: Builder, ctx: Context) -> None:
    """Row families ``periodic_q`` or ``boundary_q``, ``impact_momentum`` and
    ``impulse_friction``, per boundary."""
    sched = ctx.schedule
    perm = list(ctx.geom.relabel_permutation(sched.leg_relabel))
    q, dq = b.var("q"), b.var("dq")
    impact = impact_function(ctx)
    coords = row_names(ctx.geom.coord_names)  # a boundary's label index: the domain it enters
    for t in sched.transitions:
        q_post, dq_post = q[:, t.post], dq[:, t.post]
        if t.periodic:  # the wrap from the last node to the first, relabelled by R (eq. 8)
            q_pre_mapped, dq_pre_mapped = q[:, t.pre][perm], dq[:, t.pre][perm]
            b.row("periodic_q", q_post[2:] - q_pre_mapped[2:], 0.0, 0.0, coords[2:],
                  t.post_domain)
        else:
            dq_pre_mapped = dq[:, t.pre]
            b.row("boundary_q", q_post - q[:, t.pre], 0.0, 0.0, coords, t.post_domain)
        imp_t, imp_n = b.var("imp_t")[:, t.post_domain], b.var("imp_n")[:, t.post_domain]
        b.row("impact_momentum", impact(q_post, dq_post, dq_pre_mapped, imp_t, imp_n),
              0.0, 0.0, coords, t.post_domain)
        add_impulse_friction(b, ctx, imp_t, imp_n, t.post_domain)


def add_impulse_friction(b: Builder, ctx: Context, imp_t, imp_n, domain: int) -> None:
    """Rows ``impulse_friction`` of the impulses into ``domain``: mu Lambda_n - Lambda_t
    and mu Lambda_n + Lambda_t, >= 0 with ``formulation.impulse_friction`` (else free)."""
    mu = ctx.terrain.friction
    lo = 0.0 if ctx.f.impulse_friction else -INF
    b.row("impulse_friction", ca.vertcat(mu * imp_n - imp_t, mu * imp_n + imp_t), lo, INF,
          row_names(ctx.contacts, "-") + row_names(ctx.contacts, "+"), domain)


def add_periodic_step(b: Builder, ctx: Context) -> None:
    """Row families ``periodic_travel``, ``periodic_shift`` (eq. 8), ``speed``, ``step_time``,
    ``origin``; leaves ``travel`` (d, m) and ``step_time`` (s) in ``b.values`` for the cost."""
    sched, f, model = ctx.schedule, ctx.f, ctx.model
    q, dq, dts = b.var("q"), b.var("dq"), b.var("dt")
    last = sched.n_nodes - 1
    q_start, q_end = q[:, 0], q[:, last]
    com_start, _ = model.com(q_start, dq[:, 0])
    com_end, _ = model.com(q_end, dq[:, last])
    # eq. 8: x_com(q_end) - x_com(q_start) = d, with d >= d_min by bounds (stairs: d = tread)
    travel = b.var("step")[0, 0]
    b.row("periodic_travel", com_end[0] - com_start[0] - travel, 0.0, 0.0)
    # the periodic shift follows the terrain: dz = dx tan(alpha) (+ one riser on stairs)
    slope_rate, dz_fixed = periodic_shift(ctx.terrain)
    b.row("periodic_shift", (q_end[1] - q_start[1]) - slope_rate * (q_end[0] - q_start[0]),
          dz_fixed, dz_fixed)
    step_time = 0  # T = sum_n (M_n - 1)/2 dt_n
    for n, domain in enumerate(sched.domains):
        step_time += domain.intervals * dts[n]
    # rows that a formulation may not need keep their place with free bounds, so that every
    # formulation has the same rows and only bounds differ
    b.row("speed", travel / step_time, -INF if f.min_speed is None else f.min_speed, INF)
    b.row("step_time", step_time, f.step_time[0] if f.step_time[0] > 0 else -INF,
          f.step_time[1])
    p0, _, _ = model.contacts(q_start, dq[:, 0])
    toe_x = p0[0, model.contact_index(sched.stance_toe())]  # the stance toe is the origin
    b.row("origin", toe_x, 0.0 if f.pin_origin else -INF, 0.0 if f.pin_origin else INF)
    b.values["travel"], b.values["step_time"] = travel, step_time
