"""The cost of transport and its regulariser (eq. 9-11), and the power slack rows.

|u qdot| is made smooth by two non-negative slacks per actuated joint, p+ - p- = u qdot
(row family ``power``), whose sum p+ + p- equals |u qdot| at the optimum (eq. 9). The
energy of domain n is the Simpson quadrature of that power with weights times dt_n (eq. 10);
the COT is the energy per weight and step length d (eq. 11). The regulariser adds
accelerations (same quadrature) and torque rates, each with its formulation weight.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from pipeline.collocation import gauss_legendre, hermite_rate_at, quadratic_at, simpson_weights
from pipeline.nlp.builder import Builder, row_names
from pipeline.nlp.context import Context


def add_power_slacks(b: Builder, ctx: Context) -> None:
    """Row family ``power`` (nu rows per node, = 0): p+ - p- - u qdot_actuated (eq. 9)."""
    node = ctx.node
    dq_act = node["dq"][list(ctx.geom.actuated)]
    # with the Gauss-point quadrature these slacks are fixed at 0 and their rows freed
    bound = math.inf if ctx.f.cot_quadrature_points > 0 else 0.0
    b.node_row("power", node["pow_pos"] - node["pow_neg"] - node["u"] * dq_act, -bound, bound,
               row_names(ctx.joints))


def add_power_quadrature(b: Builder, ctx: Context) -> None:
    """Row family ``power_quadrature`` (nu G rows per interval, = 0): at each Gauss point
    tau_g, p+_g - p-_g - u(tau_g) qdot(tau_g) on the interval's interpolants (Hermite qdot,
    quadratic u: what eq. 3 collocates), so the COT integrates |power| between the nodes
    too. No rows without ``formulation.cot_quadrature_points``."""
    points = ctx.f.cot_quadrature_points
    if points == 0:
        return
    nq, nu, act = ctx.geom.nq, ctx.geom.nu, list(ctx.geom.actuated)
    q0, q1, v0, v1 = (ca.SX.sym(n, nq) for n in ("q0", "q1", "dq0", "dq1"))
    u0, um, u1 = (ca.SX.sym(n, nu) for n in ("u0", "um", "u1"))
    dt, pp, pn = ca.SX.sym("dt"), ca.SX.sym("pp", nu * points), ca.SX.sym("pn", nu * points)
    rows = []
    for g, tau in enumerate(gauss_legendre(points)[0]):
        rate = hermite_rate_at(q0, q1, v0, v1, dt, float(tau))[act]
        power = quadratic_at(u0, um, u1, float(tau)) * rate
        rows.append(pp[g * nu:(g + 1) * nu] - pn[g * nu:(g + 1) * nu] - power)
    fn = ca.Function("power_quadrature", [q0, q1, v0, v1, u0, um, u1, dt, pp, pn],
                     [ca.vertcat(*rows)])
    ivs = ctx.schedule.intervals
    k0, km, k1 = ([iv.k0 for iv in ivs], [iv.km for iv in ivs], [iv.k1 for iv in ivs])
    Q, DQ, U, dts = b.var("q"), b.var("dq"), b.var("u"), b.var("dt")
    b.rows_over(["power_quadrature"], fn,
                [Q[:, k0], Q[:, k1], DQ[:, k0], DQ[:, k1], U[:, k0], U[:, km], U[:, k1],
                 ca.horzcat(*[dts[iv.n] for iv in ivs]), b.var("qpow_pos"), b.var("qpow_neg")],
                [0.0], [0.0], [ctx.quadrature_rows()])


def _quadrature_energy(b: Builder, ctx: Context):
    """Sum over intervals of dt_n sum_g w_g (p+_g + p-_g), J (0 without the quadrature)."""
    points = ctx.f.cot_quadrature_points
    if points == 0:
        return 0
    w = np.repeat(gauss_legendre(points)[1], ctx.geom.nu)  # point g's weight, per joint
    per_interval = ca.mtimes(ca.DM(w).T, b.var("qpow_pos") + b.var("qpow_neg"))  # 1 x I, W
    dts = b.var("dt")
    DT = ca.horzcat(*[dts[iv.n] for iv in ctx.schedule.intervals])
    return ca.dot(per_interval, DT)


def _second_difference(m):
    """Columns k-1, k, k+1 -> m_{k+1} - 2 m_k + m_{k-1} (the node-to-node alternation)."""
    return m[:, 2:] - 2 * m[:, 1:-1] + m[:, :-2]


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
        u_dom = b.var("u")[:, nodes]
        if f.regulariser == "curvature":  # second differences: ~0 on smooth gaits
            a_dom = b.var("ddq")[:, nodes]
            reg_acc += 0.5 * dts[n] * ca.sumsqr(_second_difference(a_dom))
            reg_du += ca.sumsqr(_second_difference(u_dom)) / (0.5 * dts[n])
        else:
            reg_acc += dts[n] * ca.mtimes(node_acc[:, nodes], w)
            reg_du += ca.sumsqr(u_dom[:, 1:] - u_dom[:, :-1]) / (0.5 * dts[n])
    energy += _quadrature_energy(b, ctx)  # the node slacks are 0 when this is used
    cot = energy / (ctx.geom.weight * travel)  # eq. 11
    reg_acc_w = f.reg_acceleration * reg_acc
    reg_du_w = f.reg_torque_rate * reg_du
    b.objective = cot + reg_acc_w + reg_du_w
    b.objective_terms = ca.Function("objective_terms", [b.x],
                                    [cot, reg_acc_w, reg_du_w, travel, step_time], ["x"],
                                    ["cot", "reg_acc", "reg_du", "travel", "step_time"])
