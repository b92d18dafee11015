"""Seeded random initial guesses (Sec. V-C: 200 random guesses per terrain).

Every decision variable is drawn uniformly from a range and clipped to its bounds: joint
angles and torso pitch from their bounds, everything else from ``conf/guess/`` (where a
bound is infinite or physically absurd). The generator is seeded from (base seed, terrain
name, replicate) through :class:`numpy.random.SeedSequence`, so the same triple gives the
same guess bit for bit, on any machine, and the formulations share guesses.
"""
from __future__ import annotations

import zlib
from typing import Dict

import numpy as np

from pipeline.config import GuessConfig
from pipeline.problem import Problem


def guess_seed(base_seed: int, terrain: str, replicate: int) -> np.random.SeedSequence:
    """The seed sequence of one replicate (crc32 of the terrain name: stable across runs)."""
    return np.random.SeedSequence([int(base_seed), zlib.crc32(terrain.encode()), int(replicate)])


def random_guess(prob: Problem, cfg: GuessConfig, base_seed: int, terrain: str,
                 replicate: int) -> np.ndarray:
    """A random primal vector for ``prob`` (flat, NLP order and scaling)."""
    rng = np.random.default_rng(guess_seed(base_seed, terrain, replicate))
    geom = prob.geom
    weight = geom.weight
    slope = np.tan(prob.cfg.terrain.slope)
    arrays: Dict[str, np.ndarray] = {}
    for name, blk in prob.blocks.items():  # fixed order: the same draws for every layout
        shape = blk.shape
        if name == "q":
            lo, hi = blk.lb.copy(), blk.ub.copy()
            lo[0], hi[0] = cfg.base_x
            lo[1], hi[1] = cfg.base_z
            val = rng.uniform(lo, hi, size=shape)
            val[1] += slope * val[0]  # hip height above the ramp under it
        else:
            rng_range = {
                "dq": cfg.joint_velocity, "ddq": cfg.acceleration, "u": cfg.torque,
                "lam_n": [weight * v for v in cfg.normal_force],
                "lam_tm": [weight * v for v in cfg.tangential_force],
                "lam_tp": [weight * v for v in cfg.tangential_force],
                "gam_t": cfg.contact_velocity, "gam_n": cfg.contact_velocity,
                "pow_pos": cfg.power, "pow_neg": cfg.power,
                "imp_t": [-cfg.impulse[1], cfg.impulse[1]], "imp_n": cfg.impulse,
                "dt": cfg.dt, "step": cfg.step_length}[name]
            val = rng.uniform(rng_range[0], rng_range[1], size=shape)
        arrays[name] = np.clip(val, blk.lb, blk.ub)
    xv = np.concatenate([arrays[n].reshape(-1, order="F") for n in prob.blocks])
    return xv / prob.scale
