"""The hybrid trajectory optimization NLP (eq. 12), assembled block by block in the paper's order.

=================  =============================================  ============
module             owns                                           paper
=================  =============================================  ============
``variables``      every variable block, its bounds and scaling   eq. 12-15, 7
``dynamics``       equations of motion at every node              eq. 1, 4
``contact``        generalized contact rows at every node         eq. 13-17
``cost``           power slacks, COT and regulariser              eq. 9-11
``collocation``    Hermite-Simpson defects of every interval      eq. 3
``actuators``      torque rate between nodes (optional)           Sec. V-A
``transitions``    boundaries, impacts, periodic step             eq. 2, 7, 8
=================  =============================================  ============

Every node carries the same variables and rows; what distinguishes an active contact from
an inactive one or a guard is only the bounds (Sec. IV-A). Variable and row blocks are
kept by name (``Problem.unpack``, ``Problem.row_slices``). The node rows of dynamics,
contact and power are one function of a node's variables, so in the sx/mx builds their
rows come node by node (dynamics, contact_acceleration, contact_velocity,
contact_position, friction, power at node 0, then node 1, ...).
"""
from __future__ import annotations

import time

from pipeline.config import Config
from pipeline.method import resolve_stage
from pipeline.nlp.actuators import add_torque_rate
from pipeline.nlp.builder import Block, Builder, Label, Problem, assemble
from pipeline.nlp.collocation import add_collocation
from pipeline.nlp.contact import add_contact
from pipeline.nlp.context import Context
from pipeline.nlp.cost import add_cost, add_power_quadrature, add_power_slacks
from pipeline.nlp.dynamics import add_dynamics
from pipeline.nlp.transitions import add_boundaries, add_periodic_step
from pipeline.nlp.variables import add_variables

__all__ = ["Block", "Label", "Problem", "build_problem"]


def build_problem(cfg: Config, stage: int = 0, scale_nodes: bool = True) -> Problem:
    """Assemble the NLP of eq. 12 for one (robot, terrain, schedule, formulation) and stage
    ``stage`` of ``cfg``'s method (:func:`pipeline.method.resolve_stage`; ``Problem.cfg``
    is the stage's configuration, ``Problem.stage`` the stage; ``scale_nodes=False``: on
    ``cfg``'s own node counts)."""
    t0 = time.perf_counter()
    st = resolve_stage(cfg, stage, scale_nodes)
    ctx = Context.from_config(st.cfg, st.rows)
    b = Builder()
    add_variables(b, ctx)  # x: q, qdot, qddot, u, lambda, gamma, p+-, impulses, dt, d
    with b.node_rows(ctx.node.sym):  # one function of a node's variables, at every node
        add_dynamics(b, ctx)  # eq. 1, 4
        add_contact(b, ctx)  # eq. 13-17
        add_power_slacks(b, ctx)  # eq. 9: p+ - p- = u qdot
    add_collocation(b, ctx)  # eq. 3
    add_power_quadrature(b, ctx)  # eq. 9 between the nodes (formulation.cot_quadrature_points)
    add_torque_rate(b, ctx)  # Sec. V-A: actuator rate (robot.torque_rise_time; stage rows)
    add_boundaries(b, ctx)  # eq. 2, 7, 8
    add_periodic_step(b, ctx)  # eq. 8: travel, terrain shift; speed, step time, origin
    add_cost(b, ctx)  # eq. 9-11
    prob = assemble(b, ctx)
    prob.stage = st
    prob.build_s = time.perf_counter() - t0
    return prob
