"""The generalized contact constraint's bounds: one contact, one node, one mode (eq. 13-15).

Every contact carries the same variables (lam_n, lam_t^-, lam_t^+, gam_t, gam_n) and the
same rows (Phi(q), J qddot + Jdot qdot, mu lam_n - lam_t^- - lam_t^+) at every node; what
makes a contact active (eq. 13), inactive (eq. 14) or a guard (eq. 15) is only the bounds
derived here from the schedule and the formulation switches. Nothing else types a contact
bound. Interval constants are (lower, upper) in the variable's or row's unit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional, Tuple

from pipeline.enums import ClearanceProfile, ContactMode, RowPolicy

if TYPE_CHECKING:  # types only: the schedule passes itself in
    from pipeline.config import FormulationConfig
    from pipeline.schedule import ContactSchedule

INF = math.inf
Interval = Tuple[float, float]
FREE: Interval = (-INF, INF)
ZERO: Interval = (0.0, 0.0)
NONNEG: Interval = (0.0, INF)
NONPOS: Interval = (-INF, 0.0)


@dataclass(frozen=True)
class NodeContactBounds:
    """Bounds of one contact's variables and rows at one node (eq. 13-15).

    Rows: ``phi`` is Phi(q) (eq. 16), ``acc_t/n`` is J qddot + Jdot qdot in the contact
    frame (eq. 4), ``friction`` is mu lambda_n - lambda_t^- - lambda_t^+ (eq. 13).
    Variables (named as the NLP's blocks): ``gam_t/n`` (gamma = J qdot), ``lam_n``
    (lambda_n), ``lam_t`` (lambda_t^- and lambda_t^+ each).
    """

    mode: ContactMode
    phi: Interval
    gam_t: Interval
    gam_n: Interval
    acc_t: Interval
    acc_n: Interval
    lam_n: Interval
    lam_t: Interval
    friction: Interval


@dataclass(frozen=True)
class BoundaryImpulseBounds:
    """Bounds of one contact's impulse (the NLP's ``imp_t``, ``imp_n``; eq. 7)."""

    imp_t: Interval
    imp_n: Interval


def _flat_foot_toe(s: "ContactSchedule", n: int, k: int, contact: str,
                   f: "FormulationConfig") -> bool:
    """Heel and toe of one rigid foot both active: the toe's tangential rows repeat the heel's."""
    return (f.drop_flat_foot_redundancy and s.point_of(contact) == "toe"
            and s.node_mode(n, k, contact) is ContactMode.active
            and s.node_mode(n, k, s.partner(contact)) is ContactMode.active)


def _active_position(s: "ContactSchedule", n: int, k: int, contact: str,
                     f: "FormulationConfig") -> Interval:
    """Phi = 0 (eq. 13): at every node, or once where the span starts (index reduction)."""
    first = k == 0
    if f.position_rows is RowPolicy.every_node:
        duplicate = first and f.drop_boundary_duplicates and \
            s.prev_domain_mode(n, contact) is not ContactMode.inactive
        return FREE if duplicate else ZERO
    # once per span: the guard before it already imposed Phi = 0
    starts = first and s.is_new(n, contact) and \
        s.prev_domain_mode(n, contact) is not ContactMode.guard
    return ZERO if starts else FREE


def _active_velocity(s: "ContactSchedule", n: int, k: int, f: "FormulationConfig") -> Interval:
    """gamma = J qdot = 0 (eq. 13), per ``formulation.velocity_rows``."""
    first = k == 0
    if f.velocity_rows is RowPolicy.every_node:
        if first and f.drop_boundary_duplicates and not s.is_impact(n):
            return FREE  # the previous domain's last node imposed it on the same qdot
        return ZERO
    if f.velocity_rows is RowPolicy.once_per_span:
        # after an impact only; later nodes follow from the acceleration rows
        return ZERO if first and s.is_impact(n) else FREE
    return FREE


def anchor_node(s: "ContactSchedule", n: int) -> int:
    """The local node of domain n that carries the once-per-domain acceleration row.

    The domain's middle interval knot (an even local index): Hermite-Simpson with contact
    velocity imposed at every node leaves contact accelerations (c, -c/2, c, ...) at
    (knots, midpoints, ...) free; one row anywhere in the domain fixes c = 0.
    """
    return 2 * (s.domains[n].intervals // 2)


def _acceleration_row(s: "ContactSchedule", n: int, k: int, f: "FormulationConfig") -> bool:
    """Is J qddot + Jdot qdot = 0 (eq. 4, second line) imposed at node k of domain n?"""
    if f.acceleration_rows is RowPolicy.every_node:
        return True
    return f.acceleration_rows is RowPolicy.once_per_domain and k == anchor_node(s, n)


def active_bounds(s: "ContactSchedule", n: int, k: int, contact: str,
                  f: "FormulationConfig") -> NodeContactBounds:
    """An active contact (eq. 13): on the terrain, at rest, inside the friction cone."""
    toe = _flat_foot_toe(s, n, k, contact, f)
    vel = _active_velocity(s, n, k, f)
    if _acceleration_row(s, n, k, f):  # eq. 4, second line
        acc_t, acc_n = (FREE if toe else ZERO), ZERO
    else:  # free, or within +-acceleration_band (the same rows, other bounds)
        band = FREE if f.acceleration_band is None else \
            (-f.acceleration_band, f.acceleration_band)
        acc_t, acc_n = (FREE if toe else band), band
    return NodeContactBounds(
        ContactMode.active, _active_position(s, n, k, contact, f),
        gam_t=FREE if toe else vel, gam_n=vel, acc_t=acc_t, acc_n=acc_n,
        lam_n=stance_load_bounds(s, n, f), lam_t=ZERO if toe else NONNEG,
        friction=FREE if toe else NONNEG)


def stance_load_bounds(s: "ContactSchedule", n: int, f: "FormulationConfig") -> Interval:
    """lambda_n's bounds on an active contact (eq. 13): >= ``formulation.stance_load`` in a
    domain that ends in an impact (one with a guard contact), else >= 0."""
    return (f.stance_load, INF) if f.stance_load and s.guards(n) else NONNEG


def guard_bounds(f: "FormulationConfig") -> NodeContactBounds:
    """A guard (eq. 15): on the terrain and approaching it, still without force; with
    ``formulation.touchdown_speed`` [v_n, v_t] at most v_n towards it and v_t along it."""
    v_n, v_t = f.touchdown_speed if f.touchdown_speed is not None else (INF, INF)
    return NodeContactBounds(ContactMode.guard, ZERO, gam_t=(-v_t, v_t), gam_n=(-v_n, 0.0),
                             acc_t=FREE, acc_n=FREE, lam_n=ZERO, lam_t=ZERO,
                             friction=_inactive_friction(f))


def clearance_height(f: "FormulationConfig", s: float) -> float:
    """The swing clearance profile c(s) (m) at swing phase s in [0, 1]: zero at lift-off and
    touch-down, ``formulation.clearance`` at its top (the sine profile)."""
    return f.clearance * math.sin(math.pi * s)


def swing_floor(s: "ContactSchedule", n: int, k: int, contact: str, f: "FormulationConfig",
                clearance_node: Optional[Tuple[int, int]]) -> float:
    """Lower bound of Phi (m) of an inactive contact: the swing clearance, else 0.

    Only the swing leg's contacts (the stance heel, off the ground too, may stay low).
    """
    if f.clearance <= 0 or s.leg_of(contact) == s.leg_of(s.stance_toe()):
        return 0.0
    if f.clearance_profile is ClearanceProfile.node:
        return f.clearance if clearance_node == (n, k) else 0.0
    phase = s.swing_phase(n, k, contact)
    return 0.0 if phase is None else clearance_height(f, phase)


def inactive_bounds(s: "ContactSchedule", n: int, k: int, contact: str, f: "FormulationConfig",
                    clearance_node: Optional[Tuple[int, int]]) -> NodeContactBounds:
    """An inactive contact (eq. 14): above the terrain (by the swing clearance), no force."""
    phi = NONNEG
    if k == 0 and f.drop_boundary_duplicates:
        phi = FREE  # the previous domain's last node imposed it on the same q
    floor = swing_floor(s, n, k, contact, f, clearance_node)
    if floor > 0:
        phi = (floor, INF)
    return NodeContactBounds(ContactMode.inactive, phi, gam_t=FREE, gam_n=FREE, acc_t=FREE,
                             acc_n=FREE, lam_n=ZERO, lam_t=ZERO,
                             friction=_inactive_friction(f))


def _inactive_friction(f: "FormulationConfig") -> Interval:
    """The friction row of a contact without force: eq. 14 as written, or dropped."""
    return ZERO if f.inactive_friction_row == "equality" else FREE


def node_bounds(s: "ContactSchedule", n: int, k: int, contact: str, f: "FormulationConfig",
                clearance_node: Optional[Tuple[int, int]] = None) -> NodeContactBounds:
    """All bounds of one contact at node k of domain n (the generalized constraint)."""
    mode = s.node_mode(n, k, contact)
    if mode is ContactMode.active:
        return active_bounds(s, n, k, contact, f)
    if mode is ContactMode.guard:
        return guard_bounds(f)
    return inactive_bounds(s, n, k, contact, f, clearance_node)


def impulse_bounds(s: "ContactSchedule", n: int, contact: str,
                   f: "FormulationConfig") -> BoundaryImpulseBounds:
    """Bounds of the impulse of ``contact`` at the boundary into domain n (eq. 7)."""
    hit = s.impact_set(n, f.impact_contacts)
    if contact not in hit:
        return BoundaryImpulseBounds(ZERO, ZERO)
    flat_toe = (f.drop_flat_foot_redundancy and s.point_of(contact) == "toe"
                and s.partner(contact) in hit)
    return BoundaryImpulseBounds(ZERO if flat_toe else FREE, NONNEG)
