"""The real terrain between the nodes: heel, toe and sole against the exact eq. 17.

The optimizer sees Phi at the nodes only, and on stairs a smoothed step (5 mm logistic
edges). This check samples the Hermite interpolant of q (eq. 3) at ``verify.penetration_points``
points of every interval and measures how deep each foot's heel, toe and the sole segment
between them reach below the **exact** terrain (:func:`pipeline.terrain.segment_depth`: the
segment's points and every stair corner it spans), in every contact mode: a stance foot
resting on the smoothed edge penetrates the real one, a swing foot cuts a corner.
"""
from __future__ import annotations

from typing import List

import numpy as np

from pipeline.collocation import hermite
from pipeline.robot import feet
from pipeline.terrain import segment_depth
from pipeline.verify.context import VerifyContext


def interpolated_q(ctx: VerifyContext) -> np.ndarray:
    """q on the Hermite interpolants, ``penetration_points`` per interval (ends included)."""
    tau = np.linspace(0.0, 1.0, ctx.cfg.verify.penetration_points)
    rows = [hermite(ctx.q[iv.k0], ctx.q[iv.k1], ctx.dq[iv.k0], ctx.dq[iv.k1],
                    ctx.dt[iv.n], tau)[0] for iv in ctx.sched.intervals]
    return np.concatenate(rows, axis=0)


def check_terrain_penetration(ctx: VerifyContext) -> List[float]:
    """Depth (m) of each foot's sole segment (heel and toe included) below the exact terrain,
    at every sample of :func:`interpolated_q`."""
    terrain, names = ctx.cfg.terrain, [c.name for c in ctx.geom.contacts]
    pairs = [(names[h], names[t]) for h, t in feet(ctx.geom)]
    out = []
    for q in interpolated_q(ctx):
        pos = ctx.npm.points(q)  # positions only: no Jacobians
        out.extend(segment_depth(terrain, pos[h], pos[t]) for h, t in pairs)
    return out
