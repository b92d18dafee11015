"""Replay an optimized periodic gait in MuJoCo: feed-forward torques plus phase-based PD.

The optimized step is a reference in the step's own labels (A = stance leg, B = swing leg,
:mod:`pipeline.schedule`). The controller applies, on every actuated joint,

    tau = u*(s) + Kp (q*(s) - q) + Kd P (qdot*(s) - qdot)      (clipped to the torque limits)

where * is the optimized trajectory on its own interpolants (Hermite for the state, the
quadratic for u: the functions eq. 3 collocates) and s is a *phase* clock, not wall time:
it runs at the rate of time, but a domain that ends with an impact (a guard contact of the
schedule touching down) ends when MuJoCo reports that contact (``touchdown_debounce``, 0:
the first sample in contact). An early touchdown jumps s to the next domain; a late one
holds s at the end of the current domain until the contact comes (or ``hold_timeout``
passes), the reference continuing meanwhile along its pre-impact velocity; at either
switch q* does not step but fades from where it was to the new domain's reference over
``reference_blend``. P is the identity except within ``impact_window`` of an impact, where
it removes from the velocity error what the impact's impulses can change (the
impact-invariant projection, :class:`pipeline.sim_control.ImpactProjection`), so the
derivative term does not fight the velocity jump. At the end of the step the legs are
relabelled (eq. 8's R) and s restarts. The contact schedule drives all of this; nothing is
re-typed.

The controller's parts (reference, phase clock, contact debouncer, projection, PD law) are
in :mod:`pipeline.sim_control`; this module runs them in MuJoCo and summarises the walk.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from pipeline.config import TerrainConfig
from pipeline.validate_config import Perturbation, ValidateConfig
from pipeline.enums import ContactMode
from pipeline.mjcf import MjcfOptions, mjcf, simulated_height
from pipeline.npmodel import NumpyModel
from pipeline.robot import RobotGeometry
from pipeline.schedule import ContactSchedule
from pipeline.sim_control import (ContactDebouncer, GaitReference, ImpactProjection, LegLabels,
                                  PDController, PhaseClock, TorqueNoise, active_contacts)

__all__ = ["GaitReference", "Rollout", "attribute_events", "mass_matrix_error", "perturbed",
           "scheduled_events", "simulate"]


@dataclass
class Rollout:
    """What a simulated walk produced (time series in physical legs and in step labels)."""

    steps_requested: int
    steps_completed: int
    fell: bool
    fall_reason: str
    sim_time: float
    wall_s: float
    travel: float  # m, COM x travel over the completed steps
    cot_sim: float  # sum |tau qdot| dt / (m g travel), completed steps
    observed: List[List[str]]  # per step: contact events in step labels, e.g. "B_heel+"
    scheduled: List[str]
    rms: Dict[str, float]  # tracking error per labelled actuated joint, rad
    max_abs: Dict[str, float]
    feedback_share: float = math.nan  # sum |tau - u*| / sum |tau|, completed steps
    impacts: List[Tuple[int, int, float]] = field(default_factory=list)  # PhaseClock.impacts
    series: Dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def walked(self) -> bool:
        """All requested steps without a fall."""
        return self.steps_completed >= self.steps_requested and not self.fell

    @property
    def sequence_match_rate(self) -> float:
        steps = self.observed[:self.steps_completed]
        if not steps:
            return 0.0
        return sum(s == self.scheduled for s in steps) / len(steps)


def scheduled_events(schedule: ContactSchedule) -> List[str]:
    """Contact events of one step in order, from the schedule: "<label>+" touchdown,
    "<label>-" lift-off (domain n-1 -> n, and the last domain -> the relabelled first)."""
    def on(mode: ContactMode) -> bool:
        return mode is ContactMode.active

    events = []
    nd = schedule.n_domains
    for n in range(1, nd + 1):
        for c in schedule.contacts:
            before = on(schedule.domain_mode(n - 1, c))
            if n < nd:
                after = on(schedule.domain_mode(n, c))
            else:  # after the step: the relabelled contact's mode in the first domain
                relabelled = schedule.contact_relabel[c]
                after = on(schedule.domain_mode(0, relabelled))
            if before and not after:
                events.append(f"{c}-")
            elif after and not before and n < nd:
                events.append(f"{c}+")
    return events


def attribute_events(events: Sequence[Tuple[float, str, bool]], step_starts: Sequence[float],
                     label_map: Sequence[Dict[str, str]], window: float) -> List[List[str]]:
    """Per step, its contact events in step labels ("A_toe-" ...).

    An event up to ``window`` s after a step's end still belongs to that step: the
    optimized step ends exactly at the stance toe's lift-off, which the simulation sees a
    few milliseconds later (after the phase has wrapped).
    """
    starts = np.asarray(step_starts, dtype=float)
    out: List[List[str]] = [[] for _ in range(len(starts))]
    for t, phys, touching in events:
        k = int(np.searchsorted(starts + window, t, side="right") - 1)
        k = max(k, 0)
        inv = {p: lab for lab, p in label_map[k % 2].items()}
        out[k].append(f"{inv[phys]}{'+' if touching else '-'}")
    return out


class RolloutLog:
    """The time series of a rollout, one entry per control step (physical and labelled)."""

    SCALARS = ("t", "step", "phase", "domain")
    ARRAYS = ("q", "dq", "q_ref", "dq_ref", "q_lab", "dq_lab", "tau", "tau_ff", "contact")

    def __init__(self):
        self.columns: Dict[str, list] = {k: [] for k in self.SCALARS + self.ARRAYS}

    def record(self, **values) -> None:
        for k, v in values.items():
            self.columns[k].append(v)

    def series(self) -> Dict[str, np.ndarray]:
        out = {k: np.asarray(self.columns[k]) for k in self.SCALARS}
        out.update({k: np.asarray(self.columns[k], dtype=float) for k in self.ARRAYS})
        return out


class FrameRecorder:
    """Offscreen RGB frames of the first ``frame_steps`` steps at ``vcfg.gif_fps`` (or none)."""

    def __init__(self, model, vcfg: ValidateConfig, frames: Optional[list], frame_steps: int,
                 hip0: float):
        import mujoco

        self.frames, self.frame_steps, self.hip0 = frames, frame_steps, hip0
        self.period = 1.0 / vcfg.gif_fps
        self.next_frame = 0.0
        self.renderer = None
        if frames is not None:
            self.renderer = mujoco.Renderer(model, vcfg.gif_height, vcfg.gif_width)
            self.cam = mujoco.MjvCamera()
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.cam.azimuth, self.cam.elevation, self.cam.distance = 90.0, -12.0, 2.8

    def capture(self, data, q_phys: np.ndarray, step: int, t: float) -> None:
        if self.renderer is None or step >= self.frame_steps or t < self.next_frame:
            return
        self.cam.lookat[:] = [q_phys[0], 0.0, q_phys[1] - 0.35 * self.hip0]
        self.renderer.update_scene(data, camera=self.cam)
        self.frames.append(self.renderer.render().copy())
        self.next_frame += self.period

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()


class ContactSensor:
    """Raw contact state of the named contact geoms: touching if a MuJoCo contact involving
    the geom is closer than ``distance`` (m)."""

    def __init__(self, model, names: Sequence[str], distance: float):
        import mujoco

        self.names = list(names)
        self.ids = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, c): c for c in names}
        self.distance = distance

    def __call__(self, data) -> Dict[str, bool]:
        out = {c: False for c in self.names}
        for i in range(data.ncon):
            con = data.contact[i]
            for g in (con.geom1, con.geom2):
                if g in self.ids and con.dist < self.distance:
                    out[self.ids[g]] = True
        return out


def fall_reason(qpos: np.ndarray, terrain: TerrainConfig, hip0: float,
                vcfg: ValidateConfig) -> str:
    """Why the robot at ``qpos`` has fallen, or "" if it has not."""
    hip = qpos[1] - float(simulated_height(terrain, qpos[0]))
    if hip < vcfg.fall_hip_fraction * hip0:
        return f"hip height {hip:.3f} m < {vcfg.fall_hip_fraction} x {hip0:.3f} m"
    if abs(qpos[2]) > vcfg.fall_pitch:
        return f"torso pitch {qpos[2]:.2f} rad beyond {vcfg.fall_pitch} rad"
    if not np.all(np.isfinite(qpos)):
        return "simulation diverged (non-finite state)"
    return ""


def applies(p: Perturbation, terrain: TerrainConfig) -> bool:
    """Whether ``p`` can be simulated on ``terrain`` (no slope error on stairs)."""
    return not (terrain.is_stairs and p.slope_error != 0.0)


def perturbed(geom: RobotGeometry, terrain: TerrainConfig,
              p: Perturbation) -> Tuple[RobotGeometry, TerrainConfig]:
    """The robot and terrain MuJoCo simulates under ``p`` (the gait's own when nominal)."""
    i = next(k for k, b in enumerate(geom.bodies) if b.parent is None)
    torso, s = geom.bodies[i], p.torso_mass_scale
    bodies = list(geom.bodies)
    bodies[i] = replace(torso, mass=torso.mass * s, inertia=torso.inertia * s)
    geom = replace(geom, bodies=tuple(bodies), mass=geom.mass + torso.mass * (s - 1.0))
    if not applies(p, terrain):
        raise ValueError(f"{p.name}: a slope error on stairs is not simulated")
    terrain = replace(terrain, slope=terrain.slope + math.radians(p.slope_error),
                      friction=p.friction_on(terrain))
    return geom, terrain


def debouncers(geom: RobotGeometry, schedule: ContactSchedule,
               vcfg: ValidateConfig) -> Tuple[ContactDebouncer, ContactDebouncer]:
    """The contact log's debouncer and the phase clock's, both starting from the schedule's
    first domain (the optimized gait starts with exactly those contacts on the ground)."""
    start = {c.name: schedule.domain_mode(0, c.name) is ContactMode.active for c in geom.contacts}
    return (ContactDebouncer(start, vcfg.contact_debounce),
            ContactDebouncer(start, vcfg.touchdown_debounce))


def simulate(geom: RobotGeometry, terrain: TerrainConfig, schedule: ContactSchedule,
             traj: Dict[str, np.ndarray], vcfg: ValidateConfig,
             frames: Optional[list] = None, frame_steps: int = 4) -> Rollout:
    """Walk ``vcfg.steps`` steps of the periodic gait ``traj`` in MuJoCo.

    Parameters
    ----------
    frames : list, optional
        If given, RGB frames (numpy arrays) of an offscreen rendering of the first
        ``frame_steps`` steps are appended to it at ``vcfg.gif_fps`` (needs MUJOCO_GL=egl
        or osmesa).
    """
    import mujoco

    p = vcfg.perturbation
    geom, terrain = perturbed(geom, terrain, p)
    options = MjcfOptions(timestep=vcfg.timestep, solref=tuple(vcfg.solref),
                          contact_radius=vcfg.contact_radius)
    model = mujoco.MjModel.from_xml_string(mjcf(geom, terrain, options))
    data = mujoco.MjData(model)
    ref = GaitReference(traj, schedule)
    nm = NumpyModel(geom)
    labels = LegLabels(geom, schedule)
    controller = PDController(geom, labels, vcfg.kp, vcfg.kd)
    noise = TorqueNoise(geom.torque_limit, p.torque_noise, p.noise_hold, p.noise_seed)
    clock = PhaseClock(ref, vcfg.min_domain_fraction, vcfg.hold_timeout, vcfg.reference_blend)
    projection = ImpactProjection(nm, geom.actuated)
    contacts, touchdowns = debouncers(geom, schedule, vcfg)
    names = [c.name for c in geom.contacts]
    sensor = ContactSensor(model, names, vcfg.contact_distance)
    data.qpos[:] = traj["q"][0]
    data.qvel[:] = traj["dq"][0]
    mujoco.mj_forward(model, data)
    hip0 = traj["q"][0][1] - float(simulated_height(terrain, traj["q"][0][0]))
    dt = model.opt.timestep
    n_total = int(math.ceil(vcfg.steps * ref.period * vcfg.max_time_factor / dt))
    log, recorder = RolloutLog(), FrameRecorder(model, vcfg, frames, frame_steps, hip0)
    step_starts, com_at_step = [0.0], [nm.com(traj["q"][0], traj["dq"][0])[0][0]]
    fell, reason = False, ""
    t_wall = time.perf_counter()
    for _ in range(n_total):
        t = data.time
        q_phys, dq_phys = data.qpos.copy(), data.qvel.copy()
        clock.end_domain(lambda guards: all(
            touchdowns.state[labels.physical_contact(c, clock.step)] for c in guards), dt)
        if clock.wrap():  # end of the step: relabel the legs, restart the phase
            com_at_step.append(nm.com(q_phys, dq_phys)[0][0])
            step_starts.append(data.time)
            if clock.step >= vcfg.steps:
                break
        q_lab = labels.coordinates(q_phys, clock.step)
        dq_lab = labels.coordinates(dq_phys, clock.step)
        tau, (q_ref, dq_ref, u_ref, n) = pd_torques(clock, controller, projection, vcfg,
                                                    q_lab, dq_lab)
        if noise.active:  # the noisy actuator saturates at its limit too
            tau = np.clip(tau + noise(t), -geom.torque_limit, geom.torque_limit)
        data.ctrl[:] = tau
        log.record(t=t, step=clock.step, phase=clock.s, domain=n, q=q_phys, dq=dq_phys,
                   q_ref=q_ref, dq_ref=dq_ref, q_lab=q_lab, dq_lab=dq_lab, tau=tau,
                   tau_ff=labels.actuators(u_ref, clock.step),
                   contact=[contacts.state[c] for c in names])
        recorder.capture(data, q_phys, clock.step, t)
        mujoco.mj_step(model, data)
        clock.advance(dt)
        raw = sensor(data)
        contacts.update(raw, data.time)  # debounced touchdowns and lift-offs
        touchdowns.update(raw, data.time)
        reason = fall_reason(data.qpos, terrain, hip0, vcfg)
        fell = reason != ""
        if fell:
            break
    else:
        if clock.step < vcfg.steps:
            reason = f"time limit: {n_total * dt:.2f} s simulated, {clock.step} steps"
    wall = time.perf_counter() - t_wall
    recorder.close()
    out = summarise_rollout(geom, schedule, vcfg, log.series(), contacts.events, step_starts,
                            com_at_step, clock.step, fell, reason, float(data.time), wall, dt)
    out.impacts = list(clock.impacts)
    return out


def pd_torques(clock: PhaseClock, controller: PDController, projection: ImpactProjection,
               vcfg: ValidateConfig, q_lab: np.ndarray, dq_lab: np.ndarray):
    """The PD law's physical torques at the clock's reference, the velocity error projected
    within ``vcfg.impact_window`` of an impact; and the reference (q*, qdot*, u*, domain)."""
    ref = clock.reference()
    post = clock.impact_domain(vcfg.impact_window)
    project = None if post is None else (
        lambda e, c=active_contacts(clock.ref.schedule, post): projection(q_lab, e, c))
    return controller(ref[2], ref[0], ref[1], q_lab, dq_lab, clock.step, project), ref


def summarise_rollout(geom: RobotGeometry, schedule: ContactSchedule, vcfg: ValidateConfig,
                      series: Dict[str, np.ndarray], events, step_starts, com_at_step,
                      steps: int, fell: bool, reason: str, sim_time: float, wall: float,
                      dt: float) -> Rollout:
    """The :class:`Rollout` of a finished walk: travel, COT, observed events, tracking error."""
    act = np.array(geom.actuated)
    completed = min(steps, vcfg.steps)
    label_map = LegLabels(geom, schedule).contact_maps
    observed = attribute_events(events, step_starts, label_map, vcfg.event_window)
    travel = com_at_step[completed] - com_at_step[0] if completed > 0 else 0.0
    done = series["step"] < completed
    work_done = float(np.sum(np.abs(series["tau"][done] * series["dq"][done][:, act]))) * dt
    cot = work_done / (geom.weight * travel) if travel > 0 else math.nan
    tau, ff = series["tau"][done], series["tau_ff"][done]
    total = float(np.sum(np.abs(tau)))
    feedback = float(np.sum(np.abs(tau - ff))) / total if total > 0 else math.nan
    err = series["q_ref"][:, act] - series["q_lab"][:, act]
    names = [geom.coord_names[i] for i in act]
    rms = {nme: float(np.sqrt(np.mean(err[:, j] ** 2))) for j, nme in enumerate(names)}
    mx = {nme: float(np.max(np.abs(err[:, j]))) for j, nme in enumerate(names)}
    return Rollout(steps_requested=vcfg.steps, steps_completed=completed, fell=fell,
                   fall_reason=reason, sim_time=sim_time, wall_s=wall, travel=travel,
                   cot_sim=cot, observed=observed, scheduled=scheduled_events(schedule),
                   rms=rms, max_abs=mx, feedback_share=feedback, series=series)


def mass_matrix_error(geom: RobotGeometry, terrain: TerrainConfig, states: Sequence[np.ndarray],
                      velocities: Sequence[np.ndarray],
                      mjcf_geom: Optional[RobotGeometry] = None) -> Tuple[float, float]:
    """Largest relative difference of MuJoCo's M(q) and bias forces from our D(q), h (eq. 1).

    ``mjcf_geom`` (default ``geom``) is the geometry the MJCF is generated from.
    """
    import mujoco

    model = mujoco.MjModel.from_xml_string(mjcf(mjcf_geom or geom, terrain))
    data = mujoco.MjData(model)
    nm = NumpyModel(geom)
    worst_m, worst_h = 0.0, 0.0
    M = np.zeros((model.nv, model.nv))
    for q, dq in zip(states, velocities):
        data.qpos[:] = q
        data.qvel[:] = dq
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, M)
        D, h = nm.dynamics(np.asarray(q), np.asarray(dq))
        worst_m = max(worst_m, float(np.abs(M - D).max() / np.abs(D).max()))
        worst_h = max(worst_h, float(np.abs(data.qfrc_bias - h).max() / np.abs(h).max()))
    return worst_m, worst_h
