"""Which bounds and inequalities are active at a solution: the active-bound report.

Every bound is read from the built :class:`pipeline.nlp.Problem` (variable blocks'
``lb``/``ub`` in physical units, row families through ``row_slices`` with ``lbg``/``ubg``),
never re-typed; values are the solution's physical variables and its rows ``g(x)``. A bound
b is *active* where the value v satisfies

    |v - b| <= tol * max(1, |b|)        (physical units, tol = ``verify.active_tol``),

only where the bound can bind: finite, and the entry is not fixed (a variable with
lb = ub, an equality row). The report counts active entries (nodes, rows) per label; the
stored list is the distinct labels, sorted. The labels (stable names):

=============================  ================================================================
label                          active where
=============================  ================================================================
``speed``                      the ``speed`` row d / T at ``formulation.min_speed`` (eq. 8)
``step_time_lower/_upper``     the ``step_time`` row T at ``formulation.step_time``
``step_length``                the step length d at ``formulation.d_min`` (eq. 8; fixed on
                               stairs, d = tread, so never reported there)
``duration_lower:<domain>``    the domain's interval length dt_n at its lower bound
``duration_upper:<domain>``    ... at its upper bound (``schedule.dt_bounds``: the
                               per-interval ``dt_bounds``, or the domain's duration bound
                               T_n / ((M_n - 1)/2))
``torque:<joint>``             |u| at the joint's torque limit at some node
``torque_rate:<joint>``        |du/dt| between two nodes at ``robot.torque_rise_time``'s limit
``joint_lower:<joint>``        an actuated joint angle at its lower limit at some node
``joint_upper:<joint>``        ... at its upper limit
``joint_velocity:<coord>``     |qdot| of a coordinate (base rates included) at its bound
``torso_pitch``                the torso pitch q[2] at +-``torso_pitch_limit`` (Sec. V-A)
``swing_clearance``            a swing contact's height Phi at ``formulation.clearance`` at
                               the clearance node (eq. 16-17)
``acceleration_band:<contact>``  an active contact's acceleration at +-``formulation.
                               acceleration_band`` (tangential or normal) at some node
``ground_touch:<contact>``     an inactive contact's height Phi at 0 (eq. 14: it touches the
                               terrain where it must not push), other than at the clearance
``friction_cone:<contact>``    mu lam_n - lam_t^- - lam_t^+ at 0 with lam_n > tol m g: the
                               contact is at the sliding limit (eq. 13)
``normal_force_zero:<contact>``  lam_n at 0 at an active contact node (bounds [0, inf)):
                               the contact could push but does not (eq. 13); fixed lam_n
                               (guards, inactive contacts) never counts
``impulse_zero:<contact>``     an impact impulse dF_n at 0 where it may be positive (eq. 7)
=============================  ================================================================

``<joint>`` and ``<coord>`` are the robot's coordinate names (``hip_A`` ...), ``<contact>``
the schedule's contact labels (``A_heel`` ...), ``<domain>`` its domain names.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import casadi as ca
import numpy as np

from pipeline.nlp import Problem

_G_CACHE: Dict[int, Tuple["weakref.ref", ca.Function]] = {}


@dataclass
class ActiveReport:
    """The active bounds of one solution: label -> number of active entries (nodes, rows)."""

    counts: Dict[str, int] = field(default_factory=dict)
    tol: float = 0.0

    @property
    def labels(self) -> List[str]:
        """The distinct active labels, sorted (the stored ``active_bounds`` list)."""
        return sorted(k for k, n in self.counts.items() if n > 0)

    def add(self, label: str, n) -> None:
        if int(n) > 0:
            self.counts[label] = self.counts.get(label, 0) + int(n)


def at_bound(value, bound, tol: float) -> np.ndarray:
    """Where ``value`` is within ``tol * max(1, |bound|)`` of a finite ``bound`` (same units)."""
    value, bound = np.broadcast_arrays(np.asarray(value, float), np.asarray(bound, float))
    finite = np.isfinite(bound)
    gap = np.abs(value - np.where(finite, bound, 0.0))
    return finite & (gap <= tol * np.maximum(1.0, np.abs(np.where(finite, bound, 0.0))))


def constraint_values(prob: Problem, xv: np.ndarray) -> np.ndarray:
    """g(x) of every row of ``prob`` (also those not handed to IPOPT), one evaluation.

    The CasADi function of g is built once per problem (a problem is reused across seeds).
    """
    key = id(prob)
    hit = _G_CACHE.get(key)
    if hit is None or hit[0]() is not prob:
        fn = ca.Function("active_g", [prob.x], [prob.g])
        _G_CACHE[key] = (weakref.ref(prob, lambda _: _G_CACHE.pop(key, None)), fn)
        hit = _G_CACHE[key]
    return np.asarray(hit[1](np.asarray(xv, float)), dtype=float).ravel()


def _block(prob: Problem, phys: np.ndarray, name: str):
    """(value, lb, ub, free) of a variable block as [rows x columns] arrays (physical)."""
    b = prob.blocks[name]
    v = phys[b.offset:b.offset + b.size].reshape(b.shape, order="F")
    return v, b.lb, b.ub, b.lb < b.ub


def _family(prob: Problem, gv: np.ndarray, name: str, width: int = 1):
    """(value, lbg, ubg, inequality) of a row family as [items x width] arrays."""
    idx = np.concatenate([np.arange(s.start, s.stop) for s in prob.row_slices[name]])
    v, lo, hi = gv[idx], prob.lbg[idx], prob.ubg[idx]
    shape = (-1, width)
    return v.reshape(shape), lo.reshape(shape), hi.reshape(shape), (lo < hi).reshape(shape)


def _sides(rep: ActiveReport, v, lb, ub, free, tol, lower: str, upper: str) -> None:
    """Count the free entries at their lower and upper bounds under two labels."""
    rep.add(lower, np.sum(free & at_bound(v, lb, tol)))
    rep.add(upper, np.sum(free & at_bound(v, ub, tol)))


def _step_and_durations(rep: ActiveReport, prob: Problem, phys, gv, tol: float) -> None:
    """``speed``, ``step_time_*``, ``step_length``, ``duration_*:<domain>``."""
    for fam, lower, upper in (("speed", "speed", "speed"),
                              ("step_time", "step_time_lower", "step_time_upper")):
        if fam in prob.row_slices:
            _sides(rep, *_family(prob, gv, fam), tol, lower, upper)
    _sides(rep, *_block(prob, phys, "step"), tol, "step_length", "step_length")
    v, lb, ub, free = _block(prob, phys, "dt")  # [1 x domains]
    for n, domain in enumerate(prob.schedule.domains):
        col = np.s_[:, n]
        _sides(rep, v[col], lb[col], ub[col], free[col], tol,
               f"duration_lower:{domain.name}", f"duration_upper:{domain.name}")


def _joints(rep: ActiveReport, prob: Problem, phys, gv, tol: float) -> None:
    """``torque(_rate):<joint>``, ``joint_lower/upper:<joint>``, ``torso_pitch``,
    ``joint_velocity``."""
    names = prob.geom.coord_names
    v, lb, ub, free = _block(prob, phys, "u")  # [nu x nodes]
    for i, q_index in enumerate(prob.geom.actuated):
        label = f"torque:{names[q_index]}"
        _sides(rep, v[i], lb[i], ub[i], free[i], tol, label, label)
    if "torque_rate" in prob.row_slices:  # [node pairs x nu]
        rate, lo, hi, ineq = _family(prob, gv, "torque_rate", prob.geom.nu)
        for i, q_index in enumerate(prob.geom.actuated):
            label = f"torque_rate:{names[q_index]}"
            _sides(rep, rate[:, i], lo[:, i], hi[:, i], ineq[:, i], tol, label, label)
    v, lb, ub, free = _block(prob, phys, "q")  # [nq x nodes]
    for i in prob.geom.actuated:
        _sides(rep, v[i], lb[i], ub[i], free[i], tol,
               f"joint_lower:{names[i]}", f"joint_upper:{names[i]}")
    _sides(rep, v[2], lb[2], ub[2], free[2], tol, "torso_pitch", "torso_pitch")
    v, lb, ub, free = _block(prob, phys, "dq")
    for i, name in enumerate(names):
        _sides(rep, v[i], lb[i], ub[i], free[i], tol,
               f"joint_velocity:{name}", f"joint_velocity:{name}")


def _contacts(rep: ActiveReport, prob: Problem, phys, gv, tol: float) -> None:
    """``swing_clearance``, ``acceleration_band``, ``ground_touch``, ``friction_cone``,
    ``normal_force_zero``, ``impulse_zero`` per contact (contact rows are node-major)."""
    contacts = prob.schedule.contacts
    nc = len(contacts)
    lam, lam_lb, lam_ub, _ = _block(prob, phys, "lam_n")  # [contacts x nodes]
    imp, imp_lb, imp_ub, imp_free = _block(prob, phys, "imp_n")  # [contacts x domains]
    phi, phi_lo, phi_hi, phi_ineq = _family(prob, gv, "contact_position", nc)  # [nodes x nc]
    fr, fr_lo, fr_hi, fr_ineq = _family(prob, gv, "friction", nc)
    phi_at = phi_ineq & at_bound(phi, phi_lo, tol)
    clear = phi_lo > 0  # the clearance rows (one node or the profile): Phi >= c > 0
    rep.add("swing_clearance", np.sum(phi_at & clear))
    acc, acc_lo, acc_hi, acc_ineq = _family(prob, gv, "contact_acceleration", 2 * nc)
    band = acc_ineq & np.isfinite(acc_lo) & (acc_lo < 0)  # formulation.acceleration_band
    at_band = band & (at_bound(acc, acc_lo, tol) | at_bound(acc, acc_hi, tol))
    pushing = lam.T > tol * prob.geom.weight
    could_push = (lam_lb.T == 0) & (lam_ub.T > 0)
    for i, c in enumerate(contacts):
        rep.add(f"acceleration_band:{c}", np.sum(at_band[:, i] | at_band[:, nc + i]))
        rep.add(f"ground_touch:{c}", np.sum(phi_at[:, i] & ~clear[:, i] & (phi_lo[:, i] == 0)))
        rep.add(f"friction_cone:{c}", np.sum(fr_ineq[:, i] & (fr_lo[:, i] == 0)
                                             & at_bound(fr[:, i], 0.0, tol) & pushing[:, i]))
        rep.add(f"normal_force_zero:{c}", np.sum(could_push[:, i] & at_bound(lam[i], 0.0, tol)))
        rep.add(f"impulse_zero:{c}", np.sum(imp_free[i] & (imp_lb[i] == 0)
                                            & at_bound(imp[i], 0.0, tol)))


def active_report(prob: Problem, xv: np.ndarray, tol: float,
                  gv: Optional[np.ndarray] = None) -> ActiveReport:
    """The active bounds of the solution ``xv`` of ``prob`` (see the module docstring).

    Parameters
    ----------
    prob : Problem
        The NLP that was solved.
    xv : numpy.ndarray
        The solution in NLP (scaled) units, as IPOPT returns it.
    tol : float
        Relative tolerance (``verify.active_tol``): active where |v - b| <= tol max(1, |b|).
    gv : numpy.ndarray, optional
        g(x) of every row of ``prob``; evaluated here when not given.

    Returns
    -------
    ActiveReport
        Counts of active entries per label; ``.labels`` is the stored sorted list.
    """
    xv = np.asarray(xv, dtype=float).ravel()
    phys = xv * prob.scale
    gv = constraint_values(prob, xv) if gv is None else np.asarray(gv, float).ravel()
    rep = ActiveReport(tol=float(tol))
    _step_and_durations(rep, prob, phys, gv, tol)
    _joints(rep, prob, phys, gv, tol)
    _contacts(rep, prob, phys, gv, tol)
    return rep


def active_labels(prob: Problem, xv: np.ndarray, tol: float) -> List[str]:
    """The sorted distinct labels of :func:`active_report` (the stored ``active_bounds``)."""
    return active_report(prob, xv, tol).labels


__all__ = ["ActiveReport", "active_report", "active_labels", "at_bound", "constraint_values"]
