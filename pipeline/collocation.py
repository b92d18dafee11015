"""Hermite-Simpson collocation for one interval (eq. 3) and Simpson weights (eq. 10).

An interval spans nodes k-1, k, k+1 with duration ``h`` (the paper's Delta t_n); x is the
state [q, qdot] and f = xdot = [qdot, qddot]. These functions work on numpy arrays and on
CasADi expressions alike, and know nothing of the NLP.
"""
from __future__ import annotations

import numpy as np


def hs_defects(x0, xm, x1, f0, fm, f1, h):
    """Midpoint and end defects of eq. 3 (both zero on a consistent interval).

    x_k - (x_{k+1} + x_{k-1})/2 - h/8 (f_{k-1} - f_{k+1}) = 0
    x_{k+1} - x_{k-1} - h/6 (f_{k-1} + 4 f_k + f_{k+1}) = 0
    """
    mid = xm - 0.5 * (x1 + x0) - h / 8.0 * (f0 - f1)
    end = x1 - x0 - h / 6.0 * (f0 + 4.0 * fm + f1)
    return mid, end


def simpson_weights(nodes: int, h: float) -> np.ndarray:
    """Quadrature weights of eq. 10 for ``nodes`` (odd) nodes and interval length h.

    1/6 h at the two ends, 2/3 h at midpoints, 1/3 h at interior knots; they sum to
    (nodes - 1)/2 * h, the domain duration.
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
    return w * h


def hermite(x0, x1, f0, f1, h, tau):
    """Cubic Hermite interpolant on one interval at tau in [0, 1] (numpy, broadcasts).

    Returns value and time derivative. This is the interpolant that eq. 3 collocates: its
    midpoint is (x0 + x1)/2 + h/8 (f0 - f1).
    """
    tau = np.asarray(tau, dtype=float)[:, None]
    h00 = 2 * tau**3 - 3 * tau**2 + 1
    h10 = tau**3 - 2 * tau**2 + tau
    h01 = -2 * tau**3 + 3 * tau**2
    h11 = tau**3 - tau**2
    value = h00 * x0 + h10 * h * f0 + h01 * x1 + h11 * h * f1
    d00 = 6 * tau**2 - 6 * tau
    d10 = 3 * tau**2 - 4 * tau + 1
    d01 = -6 * tau**2 + 6 * tau
    d11 = 3 * tau**2 - 2 * tau
    deriv = (d00 * x0 + d01 * x1) / h + d10 * f0 + d11 * f1
    return value, deriv


def quadratic(y0, ym, y1, tau):
    """Quadratic through (0, y0), (1/2, ym), (1, y1) at tau (the HS control interpolant)."""
    tau = np.asarray(tau, dtype=float)[:, None]
    l0 = 2 * (tau - 0.5) * (tau - 1.0)
    lm = -4 * tau * (tau - 1.0)
    l1 = 2 * tau * (tau - 0.5)
    return l0 * y0 + lm * ym + l1 * y1
