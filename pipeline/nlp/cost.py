"""The cost of transport and its regulariser (eq. 9-11), and the power slack rows.

|u qdot| is made smooth by two non-negative slacks per actuated joint, p+ - p- = u qdot
(row family ``power``), whose sum p+ + p- equals |u qdot| at the optimum (eq. 9). The
energy of domain n is the Simpson quadrature of that power with weights times dt_n (eq. 10);
the COT is the energy per weight and step length d (eq. 11). The regulariser adds
accelerations (same quadrature) and torque rates, each with its formulation weight.
"""
from __future__ import annotations

import casadi as ca

from pipeline.collocation import simpson_weights
from pipeline.nlp.builder import Builder
from pipeline.nlp.context import Context


def add_power_slacks(b: Builder, ctx: Context) -> None:
    """Row family ``power`` (nu rows per node, = 0): p+ - p- - u qdot_actuated (eq. 9)."""
    node = ctx.node
    dq_act = node["dq"][list(ctx.geom.actuated)]
    b.node_row("power", node["pow_pos"] - node["pow_neg"] - node["u"] * dq_act, 0.0, 0.0)


def add_cost(b: Builder, ctx: Context) -> None:
    """The objective COT + regulariser (eq. 11) in ``b.objective``, and ``b.objective_terms``:
    x -> (cot, reg_acc, reg_du, travel (m), step_time (s)). Needs ``b.values`` of the
    periodic step (travel, step_time)."""
    sched, f = ctx.schedule, ctx.f
    dts = b.var("dt")
    travel, step_time = b.values["travel"], b.values["step_time"]
    energy = 0
    reg_acc = 0
    reg_du = 0
    node_power = ca.sum1(b.var("pow_pos") + b.var("pow_neg"))  # 1 x N, W
    node_acc = ca.sum1(b.var("ddq") ** 2)  # 1 x N
    for n, domain in enumerate(sched.domains):
        nodes = sched.domain_nodes(n)
        w = ca.DM(simpson_weights(domain.nodes, 1.0))  # eq. 10, times dt_n below
        energy += dts[n] * ca.mtimes(node_power[:, nodes], w)
        reg_acc += dts[n] * ca.mtimes(node_acc[:, nodes], w)
        u_dom = b.var("u")[:, nodes]
        reg_du += ca.sumsqr(u_dom[:, 1:] - u_dom[:, :-1]) / (0.5 * dts[n])
    cot = energy / (ctx.geom.weight * travel)  # eq. 11
    reg_acc_w = f.reg_acceleration * reg_acc
    reg_du_w = f.reg_torque_rate * reg_du
    b.objective = cot + reg_acc_w + reg_du_w
    b.objective_terms = ca.Function("objective_terms", [b.x],
                                    [cot, reg_acc_w, reg_du_w, travel, step_time], ["x"],
                                    ["cot", "reg_acc", "reg_du", "travel", "step_time"])
