"""Replay an optimized periodic gait in MuJoCo: feed-forward torques plus phase-based PD.

The optimized step is a reference in the step's own labels (A = stance leg, B = swing leg,
:mod:`pipeline.schedule`). The controller applies, on every actuated joint,

    tau = u*(s) + Kp (q*(s) - q) + Kd (qdot*(s) - qdot)        (clipped to the torque limits)

where * is the optimized trajectory on its own interpolants (Hermite for the state, the
quadratic for u: the functions eq. 3 collocates) and s is a *phase* clock, not wall time:
it runs at the rate of time, but a domain that ends with an impact (a guard contact of the
schedule touching down) ends when MuJoCo reports that contact. An early touchdown jumps s
to the next domain; a late one holds s at the end of the current domain until the contact
comes (or ``hold_timeout`` passes), the reference continuing meanwhile along its
pre-impact velocity. At the end of the step the legs are relabelled
(eq. 8's R) and s restarts. The contact schedule drives all of this; nothing is re-typed.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from pipeline.collocation import hermite, quadratic
from pipeline.config import TerrainConfig, ValidateConfig
from pipeline.mjcf import MjcfOptions, mjcf
from pipeline.npmodel import NumpyModel
from pipeline.robot import RobotGeometry
from pipeline.schedule import ContactMode, ContactSchedule
from pipeline.terrain import ground_height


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
        self.dt = np.asarray(traj["dt"], dtype=float).ravel()
        counts = schedule.node_counts
        if sum(counts) != traj["q"].shape[0]:
            raise ValueError(f"trajectory has {traj['q'].shape[0]} nodes, schedule {sum(counts)}")
        self.start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        self.intervals = [d.intervals for d in schedule.domains]
        durations = np.array([m * h for m, h in zip(self.intervals, self.dt)])
        self.boundaries = np.concatenate([[0.0], np.cumsum(durations)])  # s, domain starts
        self.period = float(self.boundaries[-1])

    def domain_at(self, s: float) -> int:
        n = int(np.searchsorted(self.boundaries, s, side="right") - 1)
        return min(max(n, 0), len(self.dt) - 1)

    def at(self, s: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """q*, qdot*, u* and the domain index at phase s (clamped to [0, T])."""
        s = min(max(s, 0.0), self.period)
        n = self.domain_at(s)
        h = self.dt[n]
        local = (s - self.boundaries[n]) / h
        i = min(int(local), self.intervals[n] - 1)
        tau = local - i
        k0 = self.start[n] + 2 * i
        q, dq, ddq, u = (self.traj[k] for k in ("q", "dq", "ddq", "u"))
        x0 = np.concatenate([q[k0], dq[k0]])
        x1 = np.concatenate([q[k0 + 2], dq[k0 + 2]])
        f0 = np.concatenate([dq[k0], ddq[k0]])
        f1 = np.concatenate([dq[k0 + 2], ddq[k0 + 2]])
        x, _ = hermite(x0, x1, f0, f1, h, [tau])
        uu = quadratic(u[k0], u[k0 + 1], u[k0 + 2], [tau])[0]
        nq = q.shape[1]
        return x[0, :nq], x[0, nq:], uu, n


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
    series: Dict[str, np.ndarray] = field(default_factory=dict)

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


def _guards(schedule: ContactSchedule, n: int) -> List[str]:
    return [c for c in schedule.contacts if schedule.domain_mode(n, c) is ContactMode.guard]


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

    options = MjcfOptions(timestep=vcfg.timestep, solref=tuple(vcfg.solref),
                          contact_radius=vcfg.contact_radius)
    model = mujoco.MjModel.from_xml_string(mjcf(geom, terrain, options))
    data = mujoco.MjData(model)
    ref = GaitReference(traj, schedule)
    nm = NumpyModel(geom)
    perm = geom.relabel_permutation(schedule.leg_relabel)  # labels <-> physical, odd steps
    act = np.array(geom.actuated)
    kp = np.tile(np.asarray(vcfg.kp, dtype=float), len(geom.legs))
    kd = np.tile(np.asarray(vcfg.kd, dtype=float), len(geom.legs))
    geom_id = {c.name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, c.name)
               for c in geom.contacts}
    id_to_contact = {v: k for k, v in geom_id.items()}
    # physical contact of a label at step k: even steps identity, odd steps relabelled
    label_map = [{c: c for c in schedule.contacts}, dict(schedule.contact_relabel)]

    q0, dq0 = traj["q"][0].copy(), traj["dq"][0].copy()
    data.qpos[:] = q0
    data.qvel[:] = dq0
    mujoco.mj_forward(model, data)
    hip0 = q0[1] - float(ground_height(terrain, q0[0]))
    scheduled = scheduled_events(schedule)
    dt = model.opt.timestep
    n_total = int(math.ceil(vcfg.steps * ref.period * vcfg.max_time_factor / dt))

    def touching() -> Dict[str, bool]:
        out = {c: False for c in geom_id}
        for i in range(data.ncon):
            con = data.contact[i]
            for g in (con.geom1, con.geom2):
                if g in id_to_contact and con.dist < vcfg.contact_distance:
                    out[id_to_contact[g]] = True
        return out

    names = [geom.coord_names[i] for i in act]
    log = {k: [] for k in ("t", "step", "phase", "domain")}
    arrays = {k: [] for k in ("q", "dq", "q_ref", "dq_ref", "q_lab", "dq_lab", "tau", "contact")}
    # contact state at the start: the schedule's first domain (the optimized gait starts
    # with exactly those contacts on the ground)
    state = {c.name: schedule.domain_mode(0, c.name) is ContactMode.active
             for c in geom.contacts}
    events: List[Tuple[float, str, bool]] = []  # (time, physical contact, touching)
    step_starts = [0.0]
    pending: Dict[str, Tuple[bool, float]] = {}
    step, s, held, n_cur = 0, 0.0, 0.0, 0
    com_start = nm.com(q0, dq0)[0][0]
    com_at_step = [com_start]
    fell, reason = False, ""
    next_frame = 0.0
    renderer = None
    if frames is not None:
        renderer = mujoco.Renderer(model, vcfg.gif_height, vcfg.gif_width)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.azimuth, cam.elevation, cam.distance = 90.0, -12.0, 2.8
    t_wall = time.perf_counter()
    for _ in range(n_total):
        t = data.time
        odd = step % 2 == 1
        q_phys, dq_phys = data.qpos.copy(), data.qvel.copy()
        q_lab = q_phys[perm] if odd else q_phys
        dq_lab = dq_phys[perm] if odd else dq_phys
        # ---- phase: impacts end a domain when the guard contacts touch (early or late).
        # n_cur is the domain the controller is in; s may only pass its end when the guard
        # contacts are down (or after hold_timeout).
        guards = _guards(schedule, n_cur)
        end = ref.boundaries[n_cur + 1]
        if guards and n_cur + 1 < schedule.n_domains:
            down = all(state[label_map[step % 2][c]] for c in guards)
            into = s - ref.boundaries[n_cur]
            if down and into > vcfg.min_domain_fraction * (end - ref.boundaries[n_cur]):
                s, n_cur, held = end, n_cur + 1, 0.0  # early or on time: post-impact domain
            elif s >= end and not down and held < vcfg.hold_timeout:
                s = end - 1e-9  # late: hold the phase, the reference extrapolates below
                held += dt
            elif s >= end:
                n_cur, held = n_cur + 1, 0.0  # hold timed out: go on without the contact
        elif s >= end and n_cur + 1 < schedule.n_domains:
            n_cur, held = n_cur + 1, 0.0  # a smooth domain change (no impact)
        if s >= ref.period:  # end of the step: relabel the legs, restart the phase
            step += 1
            s -= ref.period
            n_cur, held = 0, 0.0
            com_at_step.append(nm.com(q_phys, dq_phys)[0][0])
            step_starts.append(data.time)
            if step >= vcfg.steps:
                break
            odd = step % 2 == 1
            q_lab = q_phys[perm] if odd else q_phys
            dq_lab = dq_phys[perm] if odd else dq_phys
        q_ref, dq_ref, u_ref, n = ref.at(s)
        if held > 0.0:
            # a late impact: continue along the pre-impact velocity (the guard contact keeps
            # approaching the ground) instead of freezing q* while qdot* says "move"
            q_ref = q_ref + dq_ref * held
        tau_lab = u_ref + kp * (q_ref[act] - q_lab[act]) + kd * (dq_ref[act] - dq_lab[act])
        # labelled actuated torques -> physical actuators
        tau_full = np.zeros(geom.nq)
        tau_full[act] = tau_lab
        tau_phys = tau_full[perm][act] if odd else tau_lab
        tau_phys = np.clip(tau_phys, -geom.torque_limit, geom.torque_limit)
        data.ctrl[:] = tau_phys
        # ---- log
        log["t"].append(t)
        log["step"].append(step)
        log["phase"].append(s)
        log["domain"].append(n)
        arrays["q"].append(q_phys)
        arrays["dq"].append(dq_phys)
        arrays["q_ref"].append(q_ref)
        arrays["dq_ref"].append(dq_ref)
        arrays["q_lab"].append(q_lab)
        arrays["dq_lab"].append(dq_lab)
        arrays["tau"].append(tau_phys)
        arrays["contact"].append([state[c.name] for c in geom.contacts])
        if renderer is not None and step < frame_steps and t >= next_frame:
            cam.lookat[:] = [q_phys[0], 0.0, q_phys[1] - 0.35 * hip0]
            renderer.update_scene(data, camera=cam)
            frames.append(renderer.render().copy())
            next_frame += 1.0 / vcfg.gif_fps
        mujoco.mj_step(model, data)
        s += dt
        # ---- contact events (debounced: a change must persist contact_debounce s)
        now = touching()
        for c, v in now.items():
            if v != state[c]:
                first = pending.get(c)
                if first is None or first[0] != v:
                    pending[c] = (v, data.time)
                elif data.time - first[1] >= vcfg.contact_debounce:
                    state[c] = v
                    pending.pop(c)
                    events.append((first[1], c, v))
            else:
                pending.pop(c, None)
        # ---- falls
        qz = data.qpos
        hip = qz[1] - float(ground_height(terrain, qz[0]))
        if hip < vcfg.fall_hip_fraction * hip0:
            fell, reason = True, f"hip height {hip:.3f} m < {vcfg.fall_hip_fraction} x {hip0:.3f} m"
        elif abs(qz[2]) > vcfg.fall_pitch:
            fell, reason = True, f"torso pitch {qz[2]:.2f} rad beyond {vcfg.fall_pitch} rad"
        elif not np.all(np.isfinite(qz)):
            fell, reason = True, "simulation diverged (non-finite state)"
        if fell:
            break
    else:
        if step < vcfg.steps:
            reason = f"time limit: {n_total * dt:.2f} s simulated, {step} steps"
    wall = time.perf_counter() - t_wall
    if renderer is not None:
        renderer.close()
    series = {k: np.asarray(v) for k, v in log.items()}
    series.update({k: np.asarray(v, dtype=float) for k, v in arrays.items()})
    completed = min(step, vcfg.steps)
    observed = attribute_events(events, step_starts, label_map, vcfg.event_window)
    travel = com_at_step[completed] - com_at_step[0] if completed > 0 else 0.0
    done = series["step"] < completed
    work_done = float(np.sum(np.abs(series["tau"][done] * series["dq"][done][:, act]))) * dt
    cot = work_done / (geom.weight * travel) if travel > 0 else math.nan
    err = series["q_ref"][:, act] - series["q_lab"][:, act]
    rms = {nme: float(np.sqrt(np.mean(err[:, j] ** 2))) for j, nme in enumerate(names)}
    mx = {nme: float(np.max(np.abs(err[:, j]))) for j, nme in enumerate(names)}
    return Rollout(steps_requested=vcfg.steps, steps_completed=completed, fell=fell,
                   fall_reason=reason, sim_time=float(data.time), wall_s=wall, travel=travel,
                   cot_sim=cot, observed=observed, scheduled=scheduled, rms=rms, max_abs=mx,
                   series=series)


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
