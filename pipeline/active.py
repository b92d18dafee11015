"""Which bounds and inequalities are active at a solution: the active-bound report.

Read from IPOPT's multipliers, not from distances to bounds: an entry of x or a row of g
is *active* where its multiplier lam, on the side its sign names (CasADi/IPOPT: lam < 0 at
a lower bound, lam > 0 at an upper one), exceeds ``tol`` (``verify.active_tol``) as

    |lam| * max(1, |b|) > tol        (NLP units; b the bound on that side),

only where the bound can bind: finite, and the entry not fixed (a variable with lb = ub,
an equality row). The factor max(1, |b|) makes it the multiplier per relative change of a
large bound: rows are not scaled, so a ``torque_rate`` row (N m/s, limit 1,600) holding a
polished gait at its limit has lam ~ 6e-7 per N m/s, 1e-3 per relative change (the
rate-limited polish of tests/test_actuators.py). What an active entry *is* comes from its
registered :class:`pipeline.nlp.Label` (``Problem.var_labels``, ``Problem.row_labels``:
block or row family, contact / coordinate / domain, node), never from its bound values.
The report counts active entries (variables, rows) per label; the stored list is the
distinct labels, sorted. The labels (stable names):

=============================  ================================================================
label                          active entry
=============================  ================================================================
``speed``                      the ``speed`` row d / T (bound ``formulation.min_speed``, eq. 8)
``step_time_lower/_upper``     the ``step_time`` row T (bounds ``formulation.step_time``)
``step_length``                the step length d at ``formulation.d_min`` (eq. 8; fixed on
                               stairs, d = tread, so never reported there)
``duration_lower:<domain>``    the domain's interval length dt_n at its lower bound
``duration_upper:<domain>``    ... at its upper bound (``schedule.dt_bounds``)
``torque:<joint>``             u of the joint at its torque limit at some node
``torque_rate:<joint>``        a ``torque_rate`` row of the joint (``robot.torque_rise_time``)
``joint_lower:<joint>``        an actuated joint angle at its lower limit at some node
``joint_upper:<joint>``        ... at its upper limit
``joint_velocity:<coord>``     qdot of a coordinate (base rates included) at its bound
``torso_pitch``                q of the base's pitch coordinate at +-``torso_pitch_limit``
``swing_clearance``            a ``contact_position`` row where the schedule lifts the floor
                               above the terrain (:func:`pipeline.contact_bounds.swing_floor`
                               > 0: the swing clearance, eq. 16-17)
``acceleration_band:<contact>``  a ``contact_acceleration`` inequality row (the only ones are
                               ``formulation.acceleration_band``'s), tangential or normal
``ground_touch:<contact>``     any other ``contact_position`` inequality row: an inactive
                               contact touches the terrain (Phi >= 0, eq. 14)
``friction_cone:<contact>``    a ``friction`` row (mu lam_n - lam_t^- - lam_t^+ >= 0, eq. 13)
                               where the contact pushes, lam_n > tol m g (N; at lam_n = 0 the
                               row only restates lam_t = 0)
``normal_force_zero:<contact>``  lam_n at 0 where it may be positive (eq. 13); fixed lam_n
                               (guards, inactive contacts) never counts
``impulse_zero:<contact>``     an impact impulse dF_n at 0 where it may be positive (eq. 7)
=============================  ================================================================

``<joint>`` and ``<coord>`` are the robot's coordinate names (``hip_A`` ...), ``<contact>``
the schedule's contact labels (``A_heel`` ...), ``<domain>`` its domain names.

The tolerance, measured (flat seed 0, ramp_up_0.1 seed 0, ramp_down_0.1 seed 0 at nodes
[7,7,7,3], default config: stage 1, then the polish at [13,13,13,5]). Units are the NLP's:
lam_x per unit of the *scaled* variable x / typical (:mod:`pipeline.names`), lam_g per
unit of the row (m, m/s, N, N m/s ...), both times max(1, |b|). Over the entries the table
above can name, "active" meaning that this exceeds the slack |v - b| / max(1, |b|) (IPOPT's
central path: their product is mu, so the two sides split near sqrt(mu)):

* the polish (the report of a polished solve; mu ~ 1e-11): active from 1.3e-5 / 1.8e-5 /
  1.2e-4 (flat / ramp_down / ramp_up; torque_rate rows closing on the limit, dt) to 1.4
  (an impulse); inactive at most 5.9e-6 / 5.8e-6 / 6.0e-6 (torque_rate, friction rows
  2e-5 off). ``tol = 1e-5`` sits in that gap; the three label sets are the same for any
  tol in [1e-5, 3e-5].
* stage 1 (mu ~ 4e-8; the report of ``method=one_stage``, of a rejected polish, and of
  a polish without ``solver.compl_inf_tol``): active >= 4.9e-4, inactive up to
  3.9e-4 (Phi rows 0.6 mm above the terrain: 3.2e-4; 1e-5 at 1-2 cm), so with ``tol = 1e-5``
  a stage-1 report also names ``ground_touch`` of contacts that pass within ~1 cm of the
  terrain (and, on ramps, ``acceleration_band`` / ``impulse_zero`` entries the polish
  drops). No one tolerance separates both barriers; the default is the polish's.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from pipeline.contact_bounds import swing_floor
from pipeline.nlp import Label, Problem
from pipeline.robot import BASE_COORDS

# the floating base is (x, z, pitch): its rotation is the torso's pitch (Sec. V-A)
TORSO_PITCH = BASE_COORDS[-1]


@dataclass
class ActiveReport:
    """The active bounds of one solution: label -> number of active entries (variables, rows)."""

    counts: Dict[str, int] = field(default_factory=dict)
    tol: float = 0.0

    @property
    def labels(self) -> List[str]:
        """The distinct active labels, sorted (the stored ``active_bounds`` list)."""
        return sorted(k for k, n in self.counts.items() if n > 0)

    def add(self, label: str, n) -> None:
        if int(n) > 0:
            self.counts[label] = self.counts.get(label, 0) + int(n)


def active_entries(lam: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   tol: float) -> Tuple[np.ndarray, np.ndarray]:
    """Indices of the entries active by their multiplier, and whether at the upper bound.

    Parameters
    ----------
    lam : numpy.ndarray
        IPOPT's multipliers (NLP units): < 0 at a lower bound, > 0 at an upper bound.
    lo, hi : numpy.ndarray
        The entries' bounds (NLP units); entries with lo = hi (fixed, equality) never count.
    tol : float
        |lam| max(1, |b|) must exceed it, b the bound on the multiplier's side.
    """
    lam = np.asarray(lam, dtype=float).ravel()
    free = lo < hi
    lower = free & np.isfinite(lo) & (lam * _magnitude(lo) < -tol)
    upper = free & np.isfinite(hi) & (lam * _magnitude(hi) > tol)
    idx = np.flatnonzero(lower | upper)
    return idx, upper[idx]


def _magnitude(bound: np.ndarray) -> np.ndarray:
    """max(1, |b|), 1 where b is infinite: the multiplier per relative change of a bound
    above 1 (rows are not scaled: a torque_rate row's limit is 1,600 N m/s), per unit of
    a bound at or near 0 (Phi >= 0, lam_n >= 0)."""
    return np.maximum(1.0, np.abs(np.where(np.isfinite(bound), bound, 0.0)))


@dataclass
class _At:
    """What the labelling rules read besides the label: the problem and the solution."""

    prob: Problem
    tol: float
    lam_n: np.ndarray  # N, [nodes x contacts] (schedule order)

    @property
    def joints(self) -> List[str]:
        return [self.prob.geom.coord_names[i] for i in self.prob.geom.actuated]

    def clearance(self, lab: Label) -> bool:
        """Is the floor of contact ``lab.item``'s height at node ``lab.index`` the swing
        clearance (above the terrain)? As the schedule decides it for the bounds."""
        s, f = self.prob.schedule, self.prob.cfg.terrain_formulation
        n, k = int(self.prob.node_domain[lab.index]), int(self.prob.node_local[lab.index])
        return swing_floor(s, n, k, lab.item, f, s.clearance_node(f)) > 0

    def pushing(self, lab: Label) -> bool:
        """Does contact ``lab.item`` push at node ``lab.index`` (lam_n > tol m g)?"""
        i = self.prob.schedule.contacts.index(lab.item)
        return bool(self.lam_n[lab.index, i] > self.tol * self.prob.geom.weight)


Rule = Callable[[_At, Label, bool], Optional[str]]  # (solution, label, upper) -> report label


def _side(upper: bool) -> str:
    return "upper" if upper else "lower"


def _joint_angle(at: _At, lab: Label, upper: bool) -> Optional[str]:
    """An actuated joint's limit, or the torso pitch; the base x, z box (+-5 m) is no limit."""
    if lab.item == TORSO_PITCH:
        return "torso_pitch"
    return f"joint_{_side(upper)}:{lab.item}" if lab.item in at.joints else None


def _height(at: _At, lab: Label, upper: bool) -> str:
    return "swing_clearance" if at.clearance(lab) else f"ground_touch:{lab.item}"


VARIABLE_RULES: Dict[str, Rule] = {
    "step": lambda at, lab, up: "step_length",
    "dt": lambda at, lab, up: f"duration_{_side(up)}:{at.prob.schedule.domains[lab.index].name}",
    "u": lambda at, lab, up: f"torque:{lab.item}",
    "q": _joint_angle,
    "dq": lambda at, lab, up: f"joint_velocity:{lab.item}",
    "lam_n": lambda at, lab, up: f"normal_force_zero:{lab.item}",  # bounds [0, inf)
    "imp_n": lambda at, lab, up: f"impulse_zero:{lab.item}",  # bounds [0, inf)
}
ROW_RULES: Dict[str, Rule] = {
    "speed": lambda at, lab, up: "speed",
    "step_time": lambda at, lab, up: f"step_time_{_side(up)}",
    "torque_rate": lambda at, lab, up: f"torque_rate:{lab.item}",
    "contact_acceleration": lambda at, lab, up: f"acceleration_band:{lab.item}",
    "contact_position": _height,
    "friction": lambda at, lab, up: f"friction_cone:{lab.item}" if at.pushing(lab) else None,
}


def _count(rep: ActiveReport, at: _At, labels: List[Label], rules: Dict[str, Rule],
           lam, lo, hi) -> None:
    """Add the report label of every active entry whose family has a rule."""
    for i, upper in zip(*active_entries(lam, lo, hi, rep.tol)):
        rule = rules.get(labels[i].family)
        name = rule(at, labels[i], bool(upper)) if rule is not None else None
        if name is not None:
            rep.add(name, 1)


def active_report(prob: Problem, x: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray,
                  tol: float) -> ActiveReport:
    """The active bounds of the solution ``x`` of ``prob`` (see the module docstring).

    Parameters
    ----------
    prob : Problem
        The NLP that was solved.
    x, lam_x : numpy.ndarray
        The solution and its bound multipliers in NLP (scaled) units, as IPOPT returns
        them (length of x).
    lam_g : numpy.ndarray
        The multiplier of every row of ``prob.g`` (0 for rows not handed to IPOPT,
        :func:`pipeline.ipopt.solver_rows`), per unit of the row.
    tol : float
        ``verify.active_tol``: active where |multiplier| > tol (NLP units).

    Returns
    -------
    ActiveReport
        Counts of active entries per label; ``.labels`` is the stored sorted list.
    """
    x, lam_g = np.asarray(x, dtype=float).ravel(), np.asarray(lam_g, dtype=float).ravel()
    if lam_g.size != prob.lbg.size or np.size(lam_x) != prob.lbx.size:
        raise ValueError(f"multipliers of {np.size(lam_x)} variables and {lam_g.size} rows; "
                         f"the problem has {prob.lbx.size} and {prob.lbg.size}")
    at = _At(prob, float(tol), prob.unpack(x)["lam_n"])
    rep = ActiveReport(tol=float(tol))
    _count(rep, at, prob.var_labels, VARIABLE_RULES, lam_x, prob.lbx, prob.ubx)
    _count(rep, at, prob.row_labels, ROW_RULES, lam_g, prob.lbg, prob.ubg)
    return rep


def active_labels(prob: Problem, x: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray,
                  tol: float) -> List[str]:
    """The sorted distinct labels of :func:`active_report` (the stored ``active_bounds``)."""
    return active_report(prob, x, lam_x, lam_g, tol).labels


__all__ = ["ActiveReport", "active_entries", "active_report", "active_labels"]
