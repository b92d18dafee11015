"""The parts of the MuJoCo replay's controller (:mod:`pipeline.sim`), free of MuJoCo.

* :class:`GaitReference`: the optimized step as functions of the phase s (s), on the
  interpolants that eq. 3 collocates (Hermite for the state, the quadratic for u);
* :class:`PhaseClock`: the phase s, the domain the controller is in, the step count, the
  hold of a late impact and the blend of the reference across a switch;
* :class:`ImpactProjection`: the part of a velocity error an impact cannot change;
* :class:`ContactDebouncer`: the contact state of each physical contact point, changed
  only by a touchdown or lift-off that persists;
* :class:`LegLabels` and :class:`PDController`: step labels <-> physical legs, and the
  law tau = u* + Kp (q* - q) + Kd (qdot* - qdot), clipped to the torque limits.
"""
from __future__ import annotations

import math
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from pipeline.collocation import hermite, node_state, quadratic
from pipeline.enums import ContactMode
from pipeline.npmodel import NumpyModel
from pipeline.robot import RobotGeometry
from pipeline.schedule import ContactSchedule


class GaitReference:
    """The optimized step as functions of the phase s in [0, T] (s), in step labels.

    Parameters
    ----------
    traj : dict
        Trajectory arrays of one solve (:func:`pipeline.store.trajectory_arrays`).
    schedule : ContactSchedule
        The schedule it was solved with (node counts must match ``traj``).
    """

    def __init__(self, traj: Dict[str, np.ndarray], schedule: ContactSchedule):
        self.traj = traj
        self.schedule = schedule
        self.dt = np.asarray(traj["dt"], dtype=float).ravel()  # s, per-domain interval length
        schedule.require_mesh(traj)
        # the Hermite-Simpson intervals of each domain, in order
        self.domain_intervals = [[iv for iv in schedule.intervals if iv.n == n]
                          for n in range(schedule.n_domains)]
        durations = schedule.domain_durations(self.dt)
        self.boundaries = np.concatenate([[0.0], np.cumsum(durations)])  # s, domain starts
        self.period = float(self.boundaries[-1])

    def domain_at(self, s: float) -> int:
        n = int(np.searchsorted(self.boundaries, s, side="right") - 1)
        return min(max(n, 0), len(self.dt) - 1)

    def at(self, s: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """q*, qdot*, u* and the domain index at phase s (clamped to [0, T])."""
        s = min(max(s, 0.0), self.period)
        n = self.domain_at(s)
        dt = self.dt[n]
        local = (s - self.boundaries[n]) / dt
        i = min(int(local), len(self.domain_intervals[n]) - 1)
        tau = local - i
        iv = self.domain_intervals[n][i]
        q, dq, ddq, u = (self.traj[k] for k in ("q", "dq", "ddq", "u"))
        x0, f0 = node_state(q, dq, ddq, iv.k0)
        x1, f1 = node_state(q, dq, ddq, iv.k1)
        x, _ = hermite(x0, x1, f0, f1, dt, [tau])
        uu = quadratic(u[iv.k0], u[iv.km], u[iv.k1], [tau])[0]
        nq = q.shape[1]
        return x[0, :nq], x[0, nq:], uu, n


def active_contacts(schedule: ContactSchedule, n: int) -> List[str]:
    """Contacts (step labels) on the ground in domain n."""
    return [c for c in schedule.contacts if schedule.domain_mode(n, c) is ContactMode.active]


class PhaseClock:
    """The phase s of the reference (s), the domain the controller is in and the step count.

    The phase runs at the rate of time, but a domain that ends with an impact ends when its
    guard contacts are down: an early touchdown (after ``min_domain_fraction`` of the
    domain) jumps s to the next domain; a late one holds s at the domain's end until the
    contact comes or ``hold_timeout`` (s) passes, ``held`` (s) counting the hold. A switch
    of domain moves the reference by the difference of q* before and after it; that
    difference fades out linearly over ``blend`` s (0: a step in q*). ``impacts`` collects
    (step, domain ended, timing) per impact: the timing (s) is < 0 for an early
    touchdown, the hold for a late one. At the end of the step s restarts and the step
    count goes up (the legs swap labels).
    """

    def __init__(self, ref: GaitReference, min_domain_fraction: float, hold_timeout: float,
                 blend: float = 0.0):
        self.ref = ref
        self.min_domain_fraction = min_domain_fraction
        self.hold_timeout = hold_timeout
        self.blend = blend
        self.s = 0.0
        self.domain = 0
        self.held = 0.0
        self.step = 0
        self.offset = np.zeros(ref.traj["q"].shape[1])  # q* before - after the last switch
        self.since = math.inf  # s since the last impact
        self.impacts: List[Tuple[int, int, float]] = []

    def end_domain(self, guards_down: Callable[[List[str]], bool], dt: float) -> None:
        """Move to the next domain when the current one ends (dt: the time step, s)."""
        n, start = self.domain, self.ref.boundaries[self.domain]
        end = self.ref.boundaries[n + 1]
        has_next = n + 1 < self.ref.schedule.n_domains
        guards = self.ref.schedule.guards(n)
        if guards and has_next:
            down = guards_down(guards)
            if down and self.s - start > self.min_domain_fraction * (end - start):
                timing = self.held if self.held > 0.0 else min(self.s - end, 0.0)
                self._switch(end, n + 1, timing)  # early or on time
            elif self.s >= end and not down and self.held < self.hold_timeout:
                self.s = end - 1e-9  # late: hold the phase, the reference extrapolates
                self.held += dt
            elif self.s >= end:
                self._switch(self.s, n + 1, math.nan)  # hold timed out: no contact came
        elif self.s >= end and has_next:
            self.domain, self.held = n + 1, 0.0  # a smooth domain change (no impact)

    def _switch(self, s: float, n: int, timing: float) -> None:
        """Go to domain n at phase s after an impact (or its timeout), keeping q* where
        it was (:attr:`offset`, faded over :attr:`blend`)."""
        before = self.reference()[0]
        self.s, self.domain, self.held = s, n, 0.0
        self.offset = before - self.ref.at(self.s)[0]
        self.since = 0.0
        self.impacts.append((self.step, n - 1, timing))

    def impact_domain(self, window: float) -> Optional[int]:
        """The post-impact domain while an impact is less than ``window`` s ahead (or
        held) or behind, else None."""
        n = self.domain
        if self.since < window:
            return n
        guarded = bool(self.ref.schedule.guards(n))
        if guarded and n + 1 < self.ref.schedule.n_domains and (
                self.held > 0.0 or self.ref.boundaries[n + 1] - self.s < window):
            return n + 1
        return None

    def wrap(self) -> bool:
        """At the end of the step restart the phase in the next step; True if it did."""
        if self.s < self.ref.period:
            return False
        self.step += 1
        self.s -= self.ref.period
        self.domain, self.held = 0, 0.0
        self.offset = np.zeros_like(self.offset)  # in the old step's labels
        return True

    def advance(self, dt: float) -> None:
        self.s += dt
        self.since += dt

    def reference(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """q*, qdot*, u* and the domain of the reference at the current phase.

        During a late impact's hold the reference continues along its pre-impact velocity
        (the guard contact keeps approaching the ground) instead of freezing q* while
        qdot* says "move"; after a switch q* carries the fading :attr:`offset`.
        """
        q_ref, dq_ref, u_ref, n = self.ref.at(self.s)
        if self.held > 0.0:
            q_ref = q_ref + dq_ref * self.held
        fade = max(0.0, 1.0 - self.since / self.blend) if self.blend > 0.0 else 0.0
        if fade > 0.0:
            q_ref = q_ref + self.offset * fade
        return q_ref, dq_ref, u_ref, n


class ImpactProjection:
    """The part of a joint-velocity error that an impact cannot change.

    An impulse Lambda at the contacts C changes the velocities by D(q)^-1 J_C(q)^T Lambda
    (eq. 6), whose actuated rows span A = [D^-1 J_C^T]_act. Near an impact the velocity
    error is projected onto the complement of span(A), so the derivative term does not
    fight the velocity jump the impact makes (the impact-invariant projection of Yang and
    Posa, arXiv 2103.06907), in step labels.
    """

    def __init__(self, model: NumpyModel, actuated: Sequence[int]):
        self.model = model
        self.act = np.asarray(actuated)
        self.index = {c.name: i for i, c in enumerate(model.geom.contacts)}

    def __call__(self, q: np.ndarray, error: np.ndarray, contacts: Sequence[str]) -> np.ndarray:
        """``error`` (actuated joints, rad/s) without its part in span(A) at q."""
        zero = np.zeros_like(q)
        D, _ = self.model.dynamics(q, zero)
        J = self.model.contacts(q, zero)[1]
        Jc = np.concatenate([J[self.index[c]] for c in contacts])  # [2 |C| x nq]
        basis = np.linalg.qr(np.linalg.solve(D, Jc.T)[self.act])[0]
        return error - basis @ (basis.T @ error)


class ContactDebouncer:
    """Contact state per physical contact; a change counts once it persists ``debounce`` s.

    ``events`` collects (time the change began, contact, touching) of every accepted change.
    """

    def __init__(self, initial: Dict[str, bool], debounce: float):
        self.state = dict(initial)
        self.debounce = debounce
        self.pending: Dict[str, Tuple[bool, float]] = {}
        self.events: List[Tuple[float, str, bool]] = []

    def update(self, now: Dict[str, bool], t: float) -> None:
        """Feed the raw contact state ``now`` at time t (s)."""
        for c, v in now.items():
            if v != self.state[c]:
                first = self.pending.get(c)
                if first is None or first[0] != v:
                    self.pending[c] = (v, t)
                elif t - first[1] >= self.debounce:
                    self.state[c] = v
                    self.pending.pop(c)
                    self.events.append((first[1], c, v))
            else:
                self.pending.pop(c, None)


class LegLabels:
    """Step labels (A stance, B swing) <-> physical legs: the identity on even steps and the
    relabelling R (eq. 8) on odd ones. ``contact_maps[step % 2]`` maps a contact label to the
    physical contact point."""

    def __init__(self, geom: RobotGeometry, schedule: ContactSchedule):
        self.perm = geom.relabel_permutation(schedule.leg_relabel)
        self.act = np.array(geom.actuated)
        self.nq = geom.nq
        self.contact_maps: List[Dict[str, str]] = [{c: c for c in schedule.contacts},
                                                   dict(schedule.contact_relabel)]

    def physical_contact(self, label: str, step: int) -> str:
        return self.contact_maps[step % 2][label]

    def coordinates(self, x: np.ndarray, step: int) -> np.ndarray:
        """Physical coordinates (or velocities) in step labels (R is its own inverse)."""
        return x[self.perm] if step % 2 == 1 else x

    def actuators(self, tau_lab: np.ndarray, step: int) -> np.ndarray:
        """Actuator torques in step labels -> the physical actuators."""
        if step % 2 == 0:
            return tau_lab
        tau_full = np.zeros(self.nq)
        tau_full[self.act] = tau_lab
        return tau_full[self.perm][self.act]


class PDController:
    """Feed-forward plus PD on every actuated joint, clipped to the torque limits (N m).

    tau = u*(s) + Kp (q*(s) - q) + Kd (qdot*(s) - qdot), in step labels; ``kp``, ``kd``
    per actuator (N m/rad, N m s/rad).
    """

    def __init__(self, geom: RobotGeometry, labels: LegLabels, kp: Sequence[float],
                 kd: Sequence[float]):
        self.labels = labels
        self.act = np.array(geom.actuated)
        self.limit = geom.torque_limit
        self.kp = np.tile(np.asarray(kp, dtype=float), len(geom.legs))
        self.kd = np.tile(np.asarray(kd, dtype=float), len(geom.legs))

    def __call__(self, u_ref, q_ref, dq_ref, q_lab, dq_lab, step: int,
                 project: Optional[Callable[[np.ndarray], np.ndarray]] = None) -> np.ndarray:
        """Physical actuator torques (N m) from the reference and the labelled state;
        ``project``: applied to the velocity error (near an impact)."""
        act = self.act
        dq_err = dq_ref[act] - dq_lab[act]
        if project is not None:
            dq_err = project(dq_err)
        tau_lab = u_ref + self.kp * (q_ref[act] - q_lab[act]) + self.kd * dq_err
        return np.clip(self.labels.actuators(tau_lab, step), -self.limit, self.limit)


class TorqueNoise:
    """A seeded Gaussian torque error (N m) on every actuator: std ``fraction`` x the joint's
    torque limit, drawn anew every ``hold`` s (zero if ``fraction`` is 0)."""

    def __init__(self, limit: Sequence[float], fraction: float, hold: float, seed: int):
        self.rng = np.random.default_rng(seed)
        self.scale = fraction * np.asarray(limit, dtype=float)
        self.hold, self.next_t = hold, 0.0
        self.value = np.zeros_like(self.scale)
        self.active = bool(self.scale.any())

    def __call__(self, t: float) -> np.ndarray:
        if self.active and t >= self.next_t:
            self.value = self.rng.standard_normal(self.scale.shape) * self.scale
            self.next_t += self.hold
        return self.value
