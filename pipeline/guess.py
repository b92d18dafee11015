"""Seeded random initial guesses (Sec. V-C: 200 random guesses per terrain).

Four distributions (``guess.kind``, ``conf/guess/``), all clipped to the variables' bounds:

``uniform``
    every variable uniform in a physically scaled range of ``conf/guess/uniform.yaml``
    (joint angles and torso pitch within their bounds).
``bounds``
    the paper's ``rand()``: every variable uniform within its own bounds; where a bound is
    infinite, the ``uniform`` range supplies that side (the finite surrogate).
``smooth``
    random but smooth in time: per domain, ``guess.knots`` values drawn as ``uniform`` at
    evenly spaced times, interpolated (PCHIP) over the domain's nodes; per-domain and scalar
    blocks as ``uniform``.
``perturbed``
    the best verified gait stored in the run folder ``guess.source`` (same terrain and node
    counts) plus ``guess.noise`` x (the ``uniform`` range's width) x N(0, 1) per entry: the
    basin of attraction of a known optimum.

The generator is seeded from (base seed, terrain name, replicate) through
:class:`numpy.random.SeedSequence`, so the same triple gives the same guess bit for bit, on
any machine, and the formulations share guesses.
"""
from __future__ import annotations

import functools
import zlib
from typing import Dict, Sequence, Tuple

import numpy as np

from pipeline.config import Config, ConfigError, GuessConfig, GuessKind
from pipeline.names import VARIABLES, VariableBlock
from pipeline.nlp import Problem
from pipeline.schedule import ContactSchedule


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


def block_ranges(prob: Problem, cfg: GuessConfig, name: str) -> Tuple[np.ndarray, np.ndarray]:
    """The ``uniform`` ranges (lo, hi) of block ``name``, arrays of the block's shape.

    Joint angles and torso pitch span their bounds; the base x and z (rows 0, 1 of q) come
    from ``guess.base_x`` and ``guess.base_z``.
    """
    blk = prob.blocks[name]
    if name == "q":
        lo, hi = blk.lb.copy(), blk.ub.copy()
        lo[0], hi[0] = cfg.base_x
        lo[1], hi[1] = cfg.base_z
        return lo, hi
    lo, hi = guess_range(BY_BLOCK[name], cfg, prob.geom.weight)
    return np.full(blk.shape, lo), np.full(blk.shape, hi)


def bounded_ranges(prob: Problem, cfg: GuessConfig, name: str) -> Tuple[np.ndarray, np.ndarray]:
    """``guess=bounds``: each entry's own bounds; an infinite side from the uniform range.

    A finite bound beyond the surrogate's other side keeps the surrogate's width.
    """
    blk = prob.blocks[name]
    slo, shi = block_ranges(prob, cfg, name)
    lo = np.where(np.isfinite(blk.lb), blk.lb, np.minimum(slo, blk.ub - (shi - slo)))
    hi = np.where(np.isfinite(blk.ub), blk.ub, np.maximum(shi, lo + (shi - slo)))
    if name == "q":  # the base is free in the NLP: the surrogate is its range
        lo[:2], hi[:2] = slo[:2], shi[:2]
    return lo, hi


def _smooth_draw(rng: np.random.Generator, prob: Problem, lo: np.ndarray, hi: np.ndarray,
                 knots: int) -> np.ndarray:
    """Per domain: ``knots`` uniform draws at evenly spaced times, PCHIP over its nodes.

    ``lo``, ``hi``: [rows x nodes]. PCHIP stays within the knots' range (no overshoot).
    """
    # here, not at the top: scipy.interpolate takes ~1 s to import, and the runner's parent
    # process (which imports this module, but draws no guess) would pay it on every call
    from scipy.interpolate import PchipInterpolator

    out = np.empty(lo.shape)
    for n, m in enumerate(prob.schedule.node_counts):
        cols = prob.schedule.domain_nodes(n)
        k_lo, k_hi = lo[:, cols][:, [0]], hi[:, cols][:, [0]]
        values = rng.uniform(k_lo, k_hi, size=(lo.shape[0], knots))
        s = np.linspace(0.0, 1.0, knots)
        out[:, cols] = PchipInterpolator(s, values, axis=1)(np.linspace(0.0, 1.0, m))
    return out


@functools.lru_cache(maxsize=8)
def source_gait(source: str, terrain: str, nodes: Tuple[int, ...]) -> Tuple[Dict, str]:
    """The best verified gait of run folder ``source`` on ``terrain`` (read once per process).

    Returns the trajectory arrays and a label ``<source>:<terrain>:seed=<seed>``.

    Raises
    ------
    ConfigError
        ``guess.source`` when the folder holds no verified gait of that terrain with the same
        node counts.
    """
    from pipeline import store  # the stored gaits (lazy: only guess=perturbed reads any)

    records = store.load_records(source)
    if not records.empty:
        records = records[records["terrain"] == terrain]
        same = [store.node_counts(r) in (None, list(nodes)) for _, r in records.iterrows()]
        records = records[np.array(same, dtype=bool)] if len(records) else records
    best = store.best_solves(records)
    if terrain not in best.index:
        raise ConfigError(f"guess.source: {source} holds no verified {terrain} gait with nodes "
                          f"{list(nodes)} to perturb")
    seed = int(best.loc[terrain, "seed"])
    df = store.load_trajectories(source, terrain, [seed])
    if df.empty:
        raise ConfigError(f"guess.source: {source} has no stored trajectory of {terrain} "
                          f"seed {seed} (sweep.store_trajectories=false?)")
    return store.trajectory_arrays(df), f"{source}:{terrain}:seed={seed}"


def _draw(rng: np.random.Generator, prob: Problem, cfg: GuessConfig, name: str,
          source: Dict[str, np.ndarray]) -> np.ndarray:
    """One block's physical values [rows x columns] under ``cfg.kind``."""
    blk = prob.blocks[name]
    lo, hi = (bounded_ranges if cfg.kind is GuessKind.bounds else block_ranges)(prob, cfg, name)
    if cfg.kind is GuessKind.perturbed and name in source:
        centre = np.asarray(source[name], dtype=float)
        centre = centre.T if BY_BLOCK[name].per_node else centre
        return centre + cfg.noise * (hi - lo) * rng.standard_normal(blk.shape)
    if cfg.kind is GuessKind.smooth and BY_BLOCK[name].per_node and blk.size:
        val = _smooth_draw(rng, prob, lo, hi, cfg.knots)
    else:
        val = rng.uniform(lo, hi, size=blk.shape)
    if name == "q":  # hip height above the ramp under it
        val[1] += np.tan(prob.cfg.terrain.slope) * val[0]
    return val


def random_guess(prob: Problem, cfg: GuessConfig, base_seed: int, terrain: str,
                 replicate: int) -> np.ndarray:
    """A random primal vector for ``prob`` (flat, NLP order and scaling).

    The blocks are drawn in the order of :data:`pipeline.names.VARIABLES` (the layout of x),
    so the same seed gives the same draws whatever the formulation.
    """
    rng = np.random.default_rng(guess_seed(base_seed, terrain, replicate))
    source = guess_source(prob, cfg)[0]
    arrays: Dict[str, np.ndarray] = {}
    for block in VARIABLES:
        blk = prob.blocks[block.name]
        arrays[block.name] = np.clip(_draw(rng, prob, cfg, block.name, source), blk.lb, blk.ub)
    xv = np.concatenate([arrays[b.name].reshape(-1, order="F") for b in VARIABLES])
    return xv / prob.scale


def guess_source(prob: Problem, cfg: GuessConfig) -> Tuple[Dict[str, np.ndarray], str]:
    """(trajectory arrays, label) of the gait ``guess=perturbed`` perturbs; ({}, "") else."""
    if cfg.kind is not GuessKind.perturbed:
        return {}, ""
    return source_gait(str(cfg.source), prob.cfg.terrain.name,
                       tuple(int(m) for m in prob.schedule.node_counts))


def check_source(cfg: Config, terrains: Sequence[str]) -> None:
    """Before any solve of ``guess=perturbed``: every terrain's source gait is readable.

    Reads the folder afresh (not the per-process cache). Raises :class:`ConfigError`
    ``guess.source: ...`` otherwise; nothing to check for the other kinds.
    """
    if cfg.guess.kind is not GuessKind.perturbed:
        return
    nodes = tuple(int(m) for m in ContactSchedule.from_config(cfg.schedule, cfg.robot,
                                                              cfg.nodes).node_counts)
    for terrain in terrains:
        source_gait.__wrapped__(str(cfg.guess.source), terrain, nodes)


BY_BLOCK: Dict[str, VariableBlock] = {b.name: b for b in VARIABLES}
