"""Actuator rows beyond the variable bounds: the torque rate (``robot.torque_rise_time``).

The torque limits are bounds of the block ``u`` (:mod:`pipeline.nlp.variables`). A real
actuator also needs time to change its torque; without a limit, a COT without regulariser
drives the torques bang-bang between their limits within one node spacing, so that the
optimum sharpens with every mesh refinement (docs/benchmarks.md, issue 12). The rate of u
between consecutive nodes of a domain (spacing dt_n / 2; not across an impact, where the
controller switches) is bounded by the torque limit over the rise time.

The rows belong to the stages whose ``rows`` list ``torque_rate`` (``method.stages``): by
default the polish only. The first stage's regularised optimum stays far below any such
limit (flat: 43 N m/s against 1,600 at a 50 ms rise time), while its rows from a random
guess cost iterations (4-5x at twice the nodes) and lead to other gaits
(docs/benchmarks.md). The verifier checks the limit either way.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from pipeline.nlp.builder import Builder, row_names
from pipeline.nlp.context import Context


def node_pairs(ctx: Context):
    """(first, second, domain) index lists of the consecutive node pairs of every domain."""
    first, second, domain = [], [], []
    for n in range(ctx.schedule.n_domains):
        nodes = ctx.schedule.domain_nodes(n)
        first += range(nodes.start, nodes.stop - 1)
        second += range(nodes.start + 1, nodes.stop)
        domain += [n] * (nodes.stop - nodes.start - 1)
    return first, second, domain


def add_torque_rate(b: Builder, ctx: Context) -> None:
    """Row family ``torque_rate`` (nu rows per node pair of a domain): (u_j+1 - u_j) /
    (dt_n / 2) within +-``RobotGeometry.torque_rate_limit`` (N m/s). No rows without it,
    nor in a stage whose rows do not list ``torque_rate``."""
    limit = ctx.geom.torque_rate_limit
    if limit is None or "torque_rate" not in ctx.rows:
        return
    nu = ctx.geom.nu
    u0, u1, dt = ca.SX.sym("u0", nu), ca.SX.sym("u1", nu), ca.SX.sym("dt")
    fn = ca.Function("torque_rate", [u0, u1, dt], [(u1 - u0) / (0.5 * dt)])
    first, second, domain = node_pairs(ctx)
    U, dts = b.var("u"), b.var("dt")
    DT = ca.horzcat(*[dts[n] for n in domain])
    bound = np.repeat(np.asarray(limit, dtype=float)[:, None], len(first), axis=1)
    # a pair's label index is its first node
    b.rows_over(["torque_rate"], fn, [U[:, first], U[:, second], DT], [-bound], [bound],
                [row_names(ctx.joints)], index=first)
