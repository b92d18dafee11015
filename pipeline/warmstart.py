"""Carry a solution of one NLP over to a related one, block by block and row family by family.

The polish stage (issue 12) starts IPOPT on a second problem from the first one's primal
and dual solution. The two problems share their variable blocks and row families by name
(:mod:`pipeline.names`); what differs is only which blocks are empty or fixed and which
row families exist or are free (e.g. the Gauss-point power slacks and their rows, present
in the polish problem only). Values are moved by name, so no index is re-typed.
"""
from __future__ import annotations

from typing import Dict

import numpy as np

from pipeline.collocation import quadrature_power, resample_domain
from pipeline.names import NODE_BLOCKS
from pipeline.nlp import Problem


def _by_block(prob: Problem, xv: np.ndarray) -> Dict[str, np.ndarray]:
    """A vector over x (NLP order) split into its blocks, raw (no unscaling, no transpose)."""
    xv = np.asarray(xv, dtype=float).ravel()
    return {name: xv[b.offset:b.offset + b.size] for name, b in prob.blocks.items()}


def _join(prob: Problem, parts: Dict[str, np.ndarray]) -> np.ndarray:
    out = np.zeros(prob.x.shape[0])
    for name, b in prob.blocks.items():
        if name in parts and parts[name].size == b.size:
            out[b.offset:b.offset + b.size] = parts[name]
    return out


def transfer_primal(src: Problem, dst: Problem, xv: np.ndarray) -> np.ndarray:
    """``dst``'s primal vector (NLP units) from ``src``'s solution ``xv``.

    Shared blocks keep their values; fixed blocks of ``dst`` take their fixed value; the
    Gauss-point power slacks, when ``dst`` has them, start at max(+-u qdot, 0) on the
    interpolants of the solution, which satisfies their rows exactly.
    """
    x = _join(dst, _by_block(src, xv))
    fixed = dst.lbx == dst.ubx
    x[fixed] = dst.lbx[fixed]
    if dst.cfg.terrain_formulation.cot_quadrature_points > 0 and \
            src.blocks["qpow_pos"].size == 0:
        x = _with_power_slacks(dst, dst.unpack(x), nodes=False)
    return x


def _with_power_slacks(dst: Problem, arrays: Dict[str, np.ndarray], nodes: bool) -> np.ndarray:
    """``dst``'s primal vector from physical ``arrays`` whose |power| slacks (at the nodes if
    ``nodes``, and at the Gauss points where ``dst`` has them) are set to max(+-u qdot, 0)."""
    act = list(dst.geom.actuated)
    if nodes:
        power = arrays["u"] * arrays["dq"][:, act]
        arrays["pow_pos"], arrays["pow_neg"] = np.maximum(power, 0), np.maximum(-power, 0)
    points = dst.cfg.terrain_formulation.cot_quadrature_points
    if points > 0:
        power = quadrature_power(arrays["q"], arrays["dq"], arrays["u"], arrays["dt"],
                                 dst.schedule.intervals, act, points)
        arrays["qpow_pos"], arrays["qpow_neg"] = np.maximum(power, 0), np.maximum(-power, 0)
    return dst.pack(arrays)


def remesh_primal(dst: Problem, gait: Dict[str, np.ndarray]) -> np.ndarray:
    """``dst``'s primal vector (NLP units) from a gait of the same schedule at other node counts.

    Per domain, every node block is evaluated at ``dst``'s nodes on the gait's own
    interpolants (:func:`pipeline.collocation.resample_domain`: q and qdot cubic Hermite,
    the rest piecewise linear), dt_n scales with the ratio of interval counts so that each
    domain keeps its duration (s), impulses and the step length are kept, the |power|
    slacks follow from u qdot; clipped to ``dst``'s bounds.

    Parameters
    ----------
    dst : Problem
        The problem to start (any node counts of the gait's schedule).
    gait : dict of str to ndarray
        A stored trajectory (:func:`pipeline.store.trajectory_arrays`: node blocks
        [nodes x n], ``dt`` [1 x domains], ``domain`` [nodes]).
    """
    domain = np.asarray(gait["domain"]).astype(int)
    dt = np.ravel(gait["dt"]).astype(float)
    counts = dst.schedule.node_counts
    arrays: Dict[str, np.ndarray] = {}
    for name in NODE_BLOCKS:
        rate = {"q": "dq", "dq": "ddq"}.get(name)
        arrays[name] = np.vstack([
            resample_domain(gait[name][domain == n], gait[rate][domain == n] if rate else None,
                            dt[n], m) for n, m in enumerate(counts)])
    old = (np.bincount(domain, minlength=len(counts)) - 1) // 2
    arrays["dt"] = (dt * old / [d.intervals for d in dst.schedule.domains]).reshape(1, -1)
    for name in ("imp_t", "imp_n", "step"):
        arrays[name] = np.asarray(gait[name], dtype=float)
    return np.clip(_with_power_slacks(dst, arrays, nodes=True), dst.lbx, dst.ubx)


def transfer_bound_duals(src: Problem, dst: Problem, lam_x: np.ndarray) -> np.ndarray:
    """``dst``'s bound multipliers from ``src``'s: shared blocks keep theirs, new ones 0."""
    lam = _join(dst, _by_block(src, lam_x))
    lam[dst.lbx == dst.ubx] = 0.0
    return lam


def transfer_row_duals(src: Problem, dst: Problem, lam_g: np.ndarray, src_rows: np.ndarray,
                       dst_rows: np.ndarray) -> np.ndarray:
    """``dst``'s row multipliers (over its solver rows) from ``src``'s (over its solver rows).

    Row families present in both with the same size keep their multipliers; new families
    start at 0; a family IPOPT does not see in ``dst`` (free rows) is dropped.
    """
    full = np.zeros(src.lbg.size)
    full[src_rows] = np.asarray(lam_g, dtype=float).ravel()
    values = src.row_values(full)
    out = np.zeros(dst.lbg.size)
    for family, slices in dst.row_slices.items():
        size = sum(s.stop - s.start for s in slices)
        if family not in values or values[family].size != size:
            continue
        start = 0
        for s in slices:
            out[s] = values[family][start:start + s.stop - s.start]
            start += s.stop - s.start
    return out[dst_rows]
