"""Hermite-Simpson collocation for one interval (eq. 3) and Simpson weights (eq. 10).

An interval spans nodes k-1, k, k+1 with duration ``dt`` (the paper's Delta t_n); x is the
state [q, qdot] and f = xdot = [qdot, qddot]. :func:`hs_defects` works on numpy arrays and
on CasADi expressions alike; the other functions are numpy. None of them knows the NLP.
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np


def hs_defects(x0, xm, x1, f0, fm, f1, h):
    """Midpoint and end defects of eq. 3 (both zero on a consistent interval).

    x_k - (x_{k+1} + x_{k-1})/2 - h/8 (f_{k-1} - f_{k+1}) = 0
    x_{k+1} - x_{k-1} - h/6 (f_{k-1} + 4 f_k + f_{k+1}) = 0

    ``h`` is the interval length dt (s); the parameter keeps its historical name because
    the NLP calls this function with it.
    """
    mid = xm - 0.5 * (x1 + x0) - h / 8.0 * (f0 - f1)
    end = x1 - x0 - h / 6.0 * (f0 + 4.0 * fm + f1)
    return mid, end


def node_state(q, dq, ddq, k: int) -> Tuple[np.ndarray, np.ndarray]:
    """State x = [q, qdot] and its rate f = [qdot, qddot] at node k of [nodes x nq] arrays."""
    return np.concatenate([q[k], dq[k]]), np.concatenate([dq[k], ddq[k]])


def interval_defects(q, dq, ddq, k0: int, km: int, k1: int, dt: float):
    """Eq. 3 defects (mid, end) of the interval on nodes k0, km, k1 of numpy node arrays.

    Parameters
    ----------
    q, dq, ddq : ndarray
        [nodes x nq] positions (rad or m), velocities and accelerations.
    k0, km, k1 : int
        Start, midpoint and end node of the interval (global indices).
    dt : float
        Interval length (s).
    """
    (x0, f0), (xm, fm), (x1, f1) = (node_state(q, dq, ddq, k) for k in (k0, km, k1))
    return hs_defects(x0, xm, x1, f0, fm, f1, dt)


def simpson_weights(nodes: int, dt: float) -> np.ndarray:
    """Quadrature weights of eq. 10 for ``nodes`` (odd) nodes and interval length dt (s).

    1/6 dt at the two ends, 2/3 dt at midpoints, 1/3 dt at interior knots; they sum to
    (nodes - 1)/2 * dt, the domain duration.
    """
    if nodes % 2 == 0 or nodes < 3:
        raise ValueError(f"Simpson weights need an odd node count >= 3, got {nodes}")
    w = np.empty(nodes)
    for j in range(nodes):  # j is 0-based here; the paper's j = 1..M_n
        if j == 0 or j == nodes - 1:
            w[j] = 1.0 / 6.0
        elif j % 2 == 1:
            w[j] = 2.0 / 3.0
        else:
            w[j] = 1.0 / 3.0
    return w * dt


def hermite(x0, x1, f0, f1, dt, tau):
    """Cubic Hermite interpolant on one interval of length dt (s) at tau in [0, 1].

    Returns value and time derivative (numpy, broadcasts). This is the interpolant that
    eq. 3 collocates: its midpoint is (x0 + x1)/2 + dt/8 (f0 - f1).
    """
    tau = np.asarray(tau, dtype=float)[:, None]
    h00 = 2 * tau**3 - 3 * tau**2 + 1
    h10 = tau**3 - 2 * tau**2 + tau
    h01 = -2 * tau**3 + 3 * tau**2
    h11 = tau**3 - tau**2
    value = h00 * x0 + h10 * dt * f0 + h01 * x1 + h11 * dt * f1
    return value, hermite_rate_at(x0, x1, f0, f1, dt, tau)


def quadratic(y0, ym, y1, tau):
    """Quadratic through (0, y0), (1/2, ym), (1, y1) at tau (the HS control interpolant)."""
    return quadratic_at(y0, ym, y1, np.asarray(tau, dtype=float)[:, None])


def hermite_rate_at(x0, x1, f0, f1, dt, tau):
    """Time derivative of the cubic Hermite interpolant of :func:`hermite` at tau.

    ``tau`` is a float (works on numpy arrays and CasADi expressions alike: the NLP's
    quadrature) or a column of points broadcasting against x0 (:func:`hermite`).
    """
    d00, d01 = 6 * tau**2 - 6 * tau, -6 * tau**2 + 6 * tau
    d10, d11 = 3 * tau**2 - 4 * tau + 1, 3 * tau**2 - 2 * tau
    return (d00 * x0 + d01 * x1) / dt + d10 * f0 + d11 * f1


def quadratic_at(y0, ym, y1, tau):
    """The quadratic through (0, y0), (1/2, ym), (1, y1) at tau (a float, for numpy and CasADi
    alike, or a column of points)."""
    l0 = 2 * (tau - 0.5) * (tau - 1.0)
    lm = -4 * tau * (tau - 1.0)
    l1 = 2 * tau * (tau - 0.5)
    return l0 * y0 + lm * ym + l1 * y1


def gauss_legendre(points: int) -> Tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [0, 1] (the weights sum to 1)."""
    x, w = np.polynomial.legendre.leggauss(points)
    return 0.5 * (x + 1.0), 0.5 * w


def resample_domain(x: np.ndarray, rate: Optional[np.ndarray], dt: float,
                    nodes: int) -> np.ndarray:
    """One domain's node block [M x n] at ``nodes`` evenly spaced nodes of the same domain.

    Where ``rate`` (the block's time derivative [M x n]) is given (q from qdot, qdot from
    qddot), on the cubic Hermite of :func:`hermite` that eq. 3 collocates; else piecewise
    linear between the nodes (accelerations, controls, forces: it keeps every node-to-node
    rate and sign, which the interval's quadratic would overshoot, and the dynamics rows,
    linear in them, nearly satisfied).

    Parameters
    ----------
    x, rate : ndarray [M x n] (M odd, >= 3); rate None for piecewise linear
    dt : float, s, the domain's interval length
    nodes : int, the new node count (odd, >= 3)

    Returns
    -------
    ndarray [nodes x n]; the first and last node keep their values.
    """
    if rate is None:
        spacing = np.linspace(0.0, x.shape[0] - 1.0, nodes)  # in old node spacings
        return np.column_stack([np.interp(spacing, np.arange(x.shape[0]), col) for col in x.T])
    intervals = (x.shape[0] - 1) // 2
    s = np.linspace(0.0, intervals, nodes)  # new nodes in units of the old intervals
    i = np.minimum(np.floor(s).astype(int), intervals - 1)
    tau, k0 = s - i, 2 * i
    return hermite(x[k0], x[k0 + 2], rate[k0], rate[k0 + 2], dt, tau)[0]


def quadrature_power(q, dq, u, dt, intervals, actuated, points: int) -> np.ndarray:
    """u qdot of the actuated joints at the Gauss points of every interval (W).

    Parameters
    ----------
    q, dq : ndarray [nodes x nq]; u : ndarray [nodes x nu]; dt : per-domain interval lengths (s)
    intervals : the schedule's HSInterval list; actuated : indices of u's joints in q
    points : Gauss-Legendre points per interval

    Returns
    -------
    ndarray [nu * points x intervals]: point g's joints in rows g nu ... (g + 1) nu - 1,
    the layout of the NLP's ``qpow_pos``/``qpow_neg`` blocks.
    """
    taus = gauss_legendre(points)[0]
    dt = np.ravel(dt)
    cols = []
    for iv in intervals:
        col = [quadratic_at(u[iv.k0], u[iv.km], u[iv.k1], float(tau))
               * hermite_rate_at(q[iv.k0], q[iv.k1], dq[iv.k0], dq[iv.k1], float(dt[iv.n]),
                                 float(tau))[list(actuated)] for tau in taus]
        cols.append(np.concatenate(col))
    return np.array(cols).T
