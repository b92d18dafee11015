"""Hermite-Simpson collocation of every interval (eq. 3).

Each interval (n, k0, km, k1) of the schedule ties the state x = [q, qdot] at its start,
midpoint and end nodes through x' = f = [qdot, qddot], with the domain's interval length
dt_n: the midpoint and end defects of :func:`pipeline.collocation.hs_defects`.
"""
from __future__ import annotations

import casadi as ca

from pipeline.collocation import hs_defects
from pipeline.nlp.builder import Builder, row_names
from pipeline.nlp.context import Context


def add_collocation(b: Builder, ctx: Context) -> None:
    """Row families ``collocation_mid``, ``collocation_end`` (2 nq rows per interval each, = 0)."""
    nq = ctx.geom.nq
    intervals = ctx.schedule.intervals
    xs = [ca.SX.sym(f"x{k}", 2 * nq) for k in range(3)]
    fs = [ca.SX.sym(f"f{k}", 2 * nq) for k in range(3)]
    dt = ca.SX.sym("dt")
    fn = ca.Function("hs_defects", [*xs, *fs, dt], list(hs_defects(*xs, *fs, dt)))
    X = ca.vertcat(b.var("q"), b.var("dq"))
    F = ca.vertcat(b.var("dq"), b.var("ddq"))
    cols = [[iv.k0 for iv in intervals], [iv.km for iv in intervals], [iv.k1 for iv in intervals]]
    dts = b.var("dt")
    DT = ca.horzcat(*[dts[iv.n] for iv in intervals])
    state = row_names(ctx.geom.coord_names, "q") + row_names(ctx.geom.coord_names, "dq")
    b.rows_over(["collocation_mid", "collocation_end"], fn,
                [*[X[:, c] for c in cols], *[F[:, c] for c in cols], DT],
                [0.0, 0.0], [0.0, 0.0], [state, state], inline=hs_defects)
