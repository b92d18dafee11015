"""Checks of the generalized contact constraints (eq. 13-17) at every node.

A contact's mode at a node comes from the schedule (:meth:`ContactSchedule.node_mode`):
*active* (eq. 13: on the ground, not slipping, pushing inside the friction cone), *guard*
(eq. 15: at a domain's last node, touching down) or *inactive* (eq. 14: no force, above
the ground). The checks are physical, not formulation-specific: contact velocity is
checked at every active node and between the nodes, even where the robust formulation
imposes it only once per span, so that drift is caught.
"""
from __future__ import annotations

import math
from typing import Dict, Iterator, List, Tuple

import numpy as np

from pipeline.collocation import hermite
from pipeline.contact_bounds import guard_bounds, stance_load_bounds, swing_floor
from pipeline.enums import ContactMode
from pipeline.verify.context import NodeContacts, VerifyContext

SLIP_TAU = (0.25, 0.75)  # points inside each interval where contact slip is checked


def _contact_nodes(ctx: VerifyContext, *modes: ContactMode
                   ) -> Iterator[Tuple[int, int, int, int, str, NodeContacts]]:
    """(node j, domain n, local node k, contact i, label c, node) where c is in ``modes``."""
    for j, n, k in ctx.node_index:
        node = ctx.nodes[j]
        for i, c in enumerate(ctx.contacts):
            if ctx.sched.node_mode(n, k, c) in modes:
                yield j, n, k, i, c, node


def _physical_force(ctx: VerifyContext, node: NodeContacts, i: int) -> Tuple[float, float]:
    """(tangential, normal) force of contact i in the terrain's frame, N."""
    return node.force[i] @ ctx.t_phys, node.force[i] @ ctx.n_phys


def _is_swing(ctx: VerifyContext, n: int, k: int, c: str) -> bool:
    """An inactive contact off the ground; not one that has just lifted off (it sits at
    Phi ~ 0 at the domain's first node; its drift is checked as contact_position before)."""
    return not (k == 0 and ctx.sched.prev_domain_mode(n, c) is not ContactMode.inactive)


def _phase(ctx: VerifyContext, n: int, k: int, c: str) -> float:
    """The swing phase of contact c at node k of domain n, -1 where it does not swing."""
    s = ctx.sched.swing_phase(n, k, c)
    return -1.0 if s is None else s


def check_contact_position(ctx: VerifyContext) -> List[float]:
    """NLP rows ``contact_position`` (eq. 13, 15, 16): |Phi(q)| of active and guard contacts, m."""
    return [abs(node.height[i]) for _, _, _, i, _, node in
            _contact_nodes(ctx, ContactMode.active, ContactMode.guard)]


def check_contact_velocity(ctx: VerifyContext) -> List[float]:
    """NLP rows ``contact_velocity`` (eq. 13, gamma = J qdot = 0) of active contacts, m/s.

    At every active node, and on the Hermite interpolant (eq. 3) at ``SLIP_TAU`` inside
    every interval whose two end nodes hold the contact active: no slip between the nodes.
    """
    out = [max(abs(node.vel[i] @ ctx.tangent), abs(node.vel[i] @ ctx.normal))
           for _, _, _, i, _, node in _contact_nodes(ctx, ContactMode.active)]
    for iv in ctx.sched.intervals:
        k0, k1 = ctx.node_index[iv.k0][2], ctx.node_index[iv.k1][2]
        stuck = [i for i, c in enumerate(ctx.contacts)
                 if ctx.sched.node_mode(iv.n, k0, c) is ContactMode.active
                 and ctx.sched.node_mode(iv.n, k1, c) is ContactMode.active]
        if not stuck:
            continue
        q_t, dq_t = hermite(ctx.q[iv.k0], ctx.q[iv.k1], ctx.dq[iv.k0], ctx.dq[iv.k1],
                            ctx.dt[iv.n], SLIP_TAU)
        for r in range(len(SLIP_TAU)):
            _, J, _ = ctx.npm.contacts(q_t[r], dq_t[r])
            for i in stuck:
                v = J[ctx.c_model[i]] @ dq_t[r]
                out.append(max(abs(v @ ctx.tangent), abs(v @ ctx.normal)))
    return out


def check_contact_acceleration(ctx: VerifyContext) -> List[float]:
    """NLP rows ``contact_acceleration`` (eq. 4, second line): |J qddot + Jdot qdot| of active
    contacts, m/s^2."""
    return [np.max(np.abs([node.acc[i] @ ctx.tangent, node.acc[i] @ ctx.normal]))
            for _, _, _, i, _, node in _contact_nodes(ctx, ContactMode.active)]


def check_guard_velocity(ctx: VerifyContext) -> List[float]:
    """NLP rows ``contact_velocity`` of guards (eq. 15, gamma_n <= 0: approaching), within
    the guard's bounds (:func:`pipeline.contact_bounds.guard_bounds`, with
    ``formulation.touchdown_speed``): the largest excess, m/s."""
    bounds = guard_bounds(ctx.cfg.terrain_formulation)
    out = []
    for _, _, _, i, _, node in _contact_nodes(ctx, ContactMode.guard):
        g_n, g_t = node.vel[i] @ ctx.normal, node.vel[i] @ ctx.tangent
        out.append(max(0.0, bounds.gam_n[0] - g_n, g_n - bounds.gam_n[1],
                       bounds.gam_t[0] - g_t, g_t - bounds.gam_t[1]))
    return out


def touchdown_speeds(ctx: VerifyContext) -> Dict[str, float]:
    """The largest speed of a contact at touch-down (its guard), towards and along the
    terrain, m/s."""
    vel = [node.vel[i] for _, _, _, i, _, node in _contact_nodes(ctx, ContactMode.guard)]
    return {"touchdown_normal_speed": max([0.0, *(max(0.0, -v @ ctx.normal) for v in vel)]),
            "touchdown_tangential_speed": max([0.0, *(abs(v @ ctx.tangent) for v in vel)])}


def check_normal_force(ctx: VerifyContext) -> List[float]:
    """Bound lambda_n >= 0 of active contacts (eq. 13), in the terrain's normal, N; >=
    ``formulation.stance_load`` in a domain that ends in an impact
    (:func:`pipeline.contact_bounds.stance_load_bounds`)."""
    f = ctx.cfg.terrain_formulation
    return [max(0.0, stance_load_bounds(ctx.sched, n, f)[0] - _physical_force(ctx, node, i)[1])
            for _, n, _, i, _, node in _contact_nodes(ctx, ContactMode.active)]


def check_friction_cone(ctx: VerifyContext) -> List[float]:
    """NLP rows ``friction`` (eq. 13, |lambda_t| <= mu lambda_n) of active contacts, physical
    frame, N."""
    mu = ctx.cfg.terrain.friction
    out = []
    for _, _, _, i, _, node in _contact_nodes(ctx, ContactMode.active):
        f_t, f_n = _physical_force(ctx, node, i)
        out.append(max(0.0, abs(f_t) - mu * f_n))
    return out


def check_inactive_force(ctx: VerifyContext) -> List[float]:
    """Bounds lambda = 0 of inactive and guard contacts (eq. 14, 15), N."""
    return [max(abs(ctx.lam_n[j, i]), abs(ctx.lam_t[j, i])) for j, _, _, i, _, _ in
            _contact_nodes(ctx, ContactMode.inactive, ContactMode.guard)]


def check_swing_clearance(ctx: VerifyContext) -> List[float]:
    """NLP rows ``contact_position`` of swing contacts (eq. 14, Phi >= the swing clearance of
    :func:`pipeline.contact_bounds.swing_floor`, 0 outside it): the shortfall, m."""
    f = ctx.cfg.terrain_formulation
    where = ctx.sched.clearance_node(f)
    return [max(0.0, swing_floor(ctx.sched, n, k, c, f, where) - node.height[i])
            for _, n, k, i, c, node in _contact_nodes(ctx, ContactMode.inactive)
            if _is_swing(ctx, n, k, c)]


def contact_metrics(ctx: VerifyContext) -> Dict[str, float]:
    """Smallest normal force (N), also before an impact, largest |f_t|/f_n, lowest and
    highest swing height (m), lowest swing height over the middle half of the swing (m),
    touch-down speeds (m/s)."""
    normal, ratio, stance = [], [], []
    for _, n, _, i, _, node in _contact_nodes(ctx, ContactMode.active):
        f_t, f_n = _physical_force(ctx, node, i)
        normal.append(f_n)
        if ctx.sched.guards(n):
            stance.append(f_n)  # a domain that ends in an impact (formulation.stance_load)
        if f_n > 1e-6:
            ratio.append(abs(f_t) / f_n)
    swing = [node.height[i] for _, n, k, i, c, node in
             _contact_nodes(ctx, ContactMode.inactive) if _is_swing(ctx, n, k, c)]
    # lowest Phi of the swing foot over the middle half of its swing (s in [1/4, 3/4]):
    # near lift-off and touch-down every gait is at Phi ~ 0, so min_swing_height says nothing
    mid = [node.height[i] for _, n, k, i, c, node in _contact_nodes(ctx, ContactMode.inactive)
           if 0.25 <= _phase(ctx, n, k, c) <= 0.75]
    # highest Phi of a swing toe during the step (clearance)
    toe = [float(node.height[i]) for _, _, _, i, c, node in
           _contact_nodes(ctx, ContactMode.inactive) if ctx.sched.point_of(c) == "toe"]
    return {"min_normal_force": min([math.inf, *normal]),
            "min_stance_load": min([math.inf, *stance]),
            "max_friction_ratio": max([0.0, *ratio]),
            "min_swing_height": min([math.inf, *swing]),
            "mid_swing_height": min([math.inf, *mid]),
            "max_swing_height": max([0.0, *toe]), **touchdown_speeds(ctx)}
