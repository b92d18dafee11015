"""The equations of motion at every node (eq. 1; eq. 4, first line).

D(q) qddot + h(q, qdot) = B u + sum_i J_i(q)^T (t lambda_t,i + n lambda_n,i), with
h = C qdot + G and lambda_t = lambda_t^+ - lambda_t^- (eq. 13). Every contact point enters
at every node; inactive contacts and guards carry zero force by their bounds.
"""
from __future__ import annotations

import casadi as ca

from pipeline.nlp.builder import Builder, row_names
from pipeline.nlp.context import Context


def generalized_force(ctx: Context) -> ca.SX:
    """B u + sum_i J_i^T F_i at one node (N, N m): the generalized force of eq. 1."""
    node = ctx.node
    t_vec, n_vec = ca.DM(ctx.tangent), ca.DM(ctx.normal)
    generalized_force = ca.mtimes(ca.DM(ctx.model.B), node["u"])
    for i, ci in enumerate(ctx.c_index):
        force = t_vec * (node["lam_tp"][i] - node["lam_tm"][i]) + n_vec * node["lam_n"][i]
        generalized_force += ca.mtimes(node.J[2 * ci:2 * ci + 2, :].T, force)
    return generalized_force


def add_dynamics(b: Builder, ctx: Context) -> None:
    """Row family ``dynamics`` (nq rows per node, = 0): eq. 1 / eq. 4, first line."""
    node = ctx.node
    b.node_row("dynamics", ca.mtimes(node.D, node["ddq"]) + node.h - generalized_force(ctx),
               0.0, 0.0, row_names(ctx.geom.coord_names))  # one row per coordinate
