"""The generalized contact constraint at every node (eq. 13-17), one set of rows for all modes.

Per contact point i, in the terrain's contact frame (t, n):

* ``contact_acceleration``: t.(J qddot + Jdot qdot), n.(J qddot + Jdot qdot) (eq. 4, 2nd line),
* ``contact_velocity``: gamma_t - t.J qdot, gamma_n - n.J qdot = 0 (eq. 13-15),
* ``contact_position``: Phi(q), the height above the terrain (eq. 16-17),
* ``friction``: mu lambda_n - lambda_t^- - lambda_t^+ (eq. 13).

Active, inactive and guard contacts differ only in the bounds of these rows and of the
contact variables, read from the schedule (eq. 13 active, 14 inactive, 15 guard).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from pipeline.nlp.builder import Builder, RowNames, row_names
from pipeline.nlp.context import Context
from pipeline.terrain import phi


def add_contact(b: Builder, ctx: Context) -> None:
    """Row families ``contact_acceleration``, ``contact_velocity``, ``contact_position``,
    ``friction`` (each 2 or 1 rows per contact point per node), with the schedule's bounds."""
    node = ctx.node
    t_vec, n_vec = ca.DM(ctx.tangent), ca.DM(ctx.normal)
    acc_t, acc_n, vel_t, vel_n, heights = [], [], [], [], []
    for i, ci in enumerate(ctx.c_index):
        Jc = node.J[2 * ci:2 * ci + 2, :]
        acc = ca.mtimes(Jc, node["ddq"]) + node.Jdot_qdot[2 * ci:2 * ci + 2]
        vel = ca.mtimes(Jc, node["dq"])
        acc_t.append(ca.dot(t_vec, acc))
        acc_n.append(ca.dot(n_vec, acc))
        vel_t.append(node["gam_t"][i] - ca.dot(t_vec, vel))
        vel_n.append(node["gam_n"][i] - ca.dot(n_vec, vel))
        heights.append(phi(ctx.terrain, node.P[0, ci], node.P[1, ci]))
    bound = ctx.contact_bounds
    per_contact = row_names(ctx.contacts)
    frame = row_names(ctx.contacts, "t") + row_names(ctx.contacts, "n")  # as acc_t, acc_n
    b.node_row("contact_acceleration", ca.vertcat(*acc_t, *acc_n),
               np.concatenate([bound("acc_t", 0), bound("acc_n", 0)]),
               np.concatenate([bound("acc_t", 1), bound("acc_n", 1)]), frame)
    b.node_row("contact_velocity", ca.vertcat(*vel_t, *vel_n), 0.0, 0.0, frame)
    b.node_row("contact_position", ca.vertcat(*heights), bound("phi", 0), bound("phi", 1),
               per_contact)
    friction = ctx.terrain.friction * node["lam_n"] - node["lam_tm"] - node["lam_tp"]
    b.node_row("friction", friction, bound("friction", 0), bound("friction", 1), per_contact)
