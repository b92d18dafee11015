"""Terrain height function Phi (eq. 16-17) for flat ground, ramps and stairs.

Phi(p) = p_z - p_x tan(alpha) - h_stair(p_x)                      (eq. 16)

h_stair is the paper's step function (eq. 17): -h behind ``w_back``, 0 on the stance tread,
+h in front of ``w_front``. The exact step has a zero derivative almost everywhere and a
jump at the edges, which gives IPOPT no information about where the next tread is; the
smoothed version replaces each jump by a logistic of width ``stair_smoothing`` (default
5 mm, much shorter than a foot), and is the default. ``stair_shape=exact`` uses eq. 17.

The origin is the stance toe at the start of the step (Sec. IV-B places it at the toe of
the trailing leg, which is the same point at the end of the step).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Tuple

import numpy as np

from pipeline.config import FrictionFrame, StairShape, TerrainConfig


# stair_shape=envelope: logistic widths by which each edge moves toward its lower tread; at 8
# the envelope is 0.03 % of h off the higher tread at the edge itself
ENVELOPE_SHIFT = 8.0

def phi(cfg: TerrainConfig, px, pz):
    """Phi of eq. 16 as a CasADi expression (px, pz: SX/MX scalars), m."""
    # imported here so that the numpy helpers below (drawing, analysis) need no CasADi
    import casadi as ca

    value = pz - px * math.tan(cfg.slope)
    if cfg.is_stairs:
        h = cfg.stair_height
        if cfg.stair_shape is StairShape.exact:
            h_stair = ca.if_else(px < cfg.stair_w_back, -h,
                                 ca.if_else(px > cfg.stair_w_front, h, 0.0))
        else:
            s = cfg.stair_smoothing
            back, front = edge_centres(cfg)
            h_stair = (-h / (1 + ca.exp((px - back) / s))
                       + h / (1 + ca.exp(-(px - front) / s)))
        value = value - h_stair
    return value


def edge_centres(cfg: TerrainConfig) -> Tuple[float, float]:
    """x (m) where the logistic of each smoothed edge (back, front) is half way up: the edges
    themselves, or with ``stair_shape=envelope`` shifted toward each edge's lower tread."""
    if cfg.stair_shape is not StairShape.envelope:
        return cfg.stair_w_back, cfg.stair_w_front
    shift = ENVELOPE_SHIFT * cfg.stair_smoothing
    up = 1.0 if cfg.stair_height > 0 else -1.0  # ascent: each edge's higher tread is in front
    return cfg.stair_w_back - up * shift, cfg.stair_w_front - up * shift


def phi_numpy(cfg: TerrainConfig, px, pz):
    """Phi of eq. 16 in numpy (independent of the CasADi graph), m."""
    px = np.asarray(px, dtype=float)
    value = np.asarray(pz, dtype=float) - px * math.tan(cfg.slope)
    if cfg.is_stairs:
        h = cfg.stair_height
        if cfg.stair_shape is StairShape.exact:
            h_stair = np.where(px < cfg.stair_w_back, -h, np.where(px > cfg.stair_w_front, h, 0.0))
        else:
            s = cfg.stair_smoothing
            back, front = edge_centres(cfg)
            h_stair = (-h * _logistic(-(px - back) / s) + h * _logistic((px - front) / s))
        value = value - h_stair
    return value


def _logistic(y):
    return 0.5 * (1.0 + np.tanh(0.5 * y))


def exact_depth(cfg: TerrainConfig, px, pz):
    """Depth (m, >= 0) of points below the **exact** terrain of eq. 16-17 (stairs unsmoothed)."""
    exact = dataclasses.replace(cfg, stair_shape=StairShape.exact)
    return np.maximum(0.0, -phi_numpy(exact, px, pz))


def stair_corners(cfg: TerrainConfig) -> Tuple[Tuple[float, float], ...]:
    """(x, z) of the exact stair's convex corners (eq. 17): at each edge, the higher tread's
    end; none on flat ground and ramps."""
    if not cfg.is_stairs:
        return ()
    h = cfg.stair_height
    return ((cfg.stair_w_back, max(-h, 0.0)), (cfg.stair_w_front, max(0.0, h)))


def segment_depth(cfg: TerrainConfig, p0: np.ndarray, p1: np.ndarray, samples: int = 11) -> float:
    """Deepest point (m, >= 0) of the segment p0-p1 (x, z) below the exact terrain.

    ``samples`` points along the segment, and every stair corner whose x the segment spans:
    there the solid reaches the higher tread, so a sole passing under a corner penetrates.
    """
    s = np.linspace(0.0, 1.0, samples)[:, None]
    pts = p0 + s * (p1 - p0)
    depth = float(exact_depth(cfg, pts[:, 0], pts[:, 1]).max())
    lo, hi = sorted((float(p0[0]), float(p1[0])))
    for xc, zc in stair_corners(cfg):
        if lo <= xc <= hi and hi > lo:
            z = p0[1] + (xc - p0[0]) / (p1[0] - p0[0]) * (p1[1] - p0[1])
            depth = max(depth, zc - float(z))
    return depth


def ground_height(cfg: TerrainConfig, px):
    """Terrain height z at horizontal position px (Phi = 0), m; for drawing."""
    return -phi_numpy(cfg, px, 0.0)


def contact_frame(cfg: TerrainConfig, frame: FrictionFrame) -> Tuple[np.ndarray, np.ndarray]:
    """Unit tangent and normal (x, z) in which forces and velocities are expressed.

    ``world``: the paper's lambda_x, lambda_z (eq. 13). ``terrain``: along and normal to the
    ramp, so that the friction cone of eq. 13 is the physical one on slopes. Stair treads
    are horizontal, so stairs use the world frame either way.
    """
    a = cfg.slope if frame is FrictionFrame.terrain else 0.0
    tangent = np.array([math.cos(a), math.sin(a)])
    normal = np.array([-math.sin(a), math.cos(a)])
    return tangent, normal


def periodic_shift(cfg: TerrainConfig) -> Tuple[float, float]:
    """(dz per unit dx, fixed dz) of the periodic step: the shift follows the terrain (eq. 8).

    Ramps: z_end - z_start = (x_end - x_start) tan(alpha). Stairs: one tread, one riser.
    """
    if cfg.is_stairs:
        return 0.0, cfg.stair_height
    return math.tan(cfg.slope), 0.0


def torso_pitch_limit(cfg: TerrainConfig, torso_pitch: float) -> float:
    """|torso pitch| bound (rad): the slope angle on a ramp, else ``formulation.torso_pitch`` (Sec. V-A)."""
    return abs(cfg.slope) if cfg.slope != 0.0 else torso_pitch
