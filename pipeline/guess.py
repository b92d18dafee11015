"""Seeded random initial guesses (Sec. V-C: 200 random guesses per terrain).

Every decision variable is drawn uniformly from a range and clipped to its bounds: joint
angles and torso pitch from their bounds, everything else from ``conf/guess/`` (where a
bound is infinite or physically absurd). The generator is seeded from (base seed, terrain
name, replicate) through :class:`numpy.random.SeedSequence`, so the same triple gives the
same guess bit for bit, on any machine, and the formulations share guesses.
"""
from __future__ import annotations

import zlib
from typing import Dict, Tuple

import numpy as np

from pipeline.config import GuessConfig
from pipeline.names import VARIABLES, VariableBlock
from pipeline.nlp import Problem


def guess_seed(base_seed: int, terrain: str, replicate: int) -> np.random.SeedSequence:
    """The seed sequence of one replicate (crc32 of the terrain name: stable across runs)."""
    return np.random.SeedSequence([int(base_seed), zlib.crc32(terrain.encode()), int(replicate)])


def guess_range(block: VariableBlock, cfg: GuessConfig, weight: float) -> Tuple[float, float]:
    """The uniform range of one variable block (physical units; ``weight`` = m g, N)."""
    lo, hi = getattr(cfg, block.guess)
    if block.symmetric_guess:
        lo = -hi
    if block.weight_units:
        lo, hi = weight * lo, weight * hi
    return lo, hi


def random_guess(prob: Problem, cfg: GuessConfig, base_seed: int, terrain: str,
                 replicate: int) -> np.ndarray:
    """A random primal vector for ``prob`` (flat, NLP order and scaling).

    The blocks are drawn in the order of :data:`pipeline.names.VARIABLES` (the layout of x),
    so the same seed gives the same draws whatever the formulation.
    """
    rng = np.random.default_rng(guess_seed(base_seed, terrain, replicate))
    slope = np.tan(prob.cfg.terrain.slope)
    arrays: Dict[str, np.ndarray] = {}
    for block in VARIABLES:
        blk = prob.blocks[block.name]
        if block.name == "q":  # angles within their bounds, the base from guess.base_x/z
            lo, hi = blk.lb.copy(), blk.ub.copy()
            lo[0], hi[0] = cfg.base_x
            lo[1], hi[1] = cfg.base_z
            val = rng.uniform(lo, hi, size=blk.shape)
            val[1] += slope * val[0]  # hip height above the ramp under it
        else:
            lo, hi = guess_range(block, cfg, prob.geom.weight)
            val = rng.uniform(lo, hi, size=blk.shape)
        arrays[block.name] = np.clip(val, blk.lb, blk.ub)
    xv = np.concatenate([arrays[b.name].reshape(-1, order="F") for b in VARIABLES])
    return xv / prob.scale
