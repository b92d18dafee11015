"""Independent verification of a returned trajectory (numpy, not the NLP's functions).

"Converged" in this project means verified: IPOPT reports success *and* every residual
family below, recomputed from the stored trajectory with :class:`pipeline.npmodel.NumpyModel`
(geometric Jacobians, no automatic differentiation), is within the tolerances of
``conf/verify/``. The checks are physical, not formulation-specific: they hold for the
robust and the paper formulation alike (e.g. contact velocity is checked at every active
node even where the robust formulation imposes it only once per span, so drift is caught).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict

import numpy as np

from pipeline.collocation import hermite, quadratic
from pipeline.config import Config, ContactMode, FrictionFrame
from pipeline.npmodel import NumpyModel
from pipeline.robot import RobotGeometry, build_geometry
from pipeline.schedule import ContactSchedule
from pipeline.terrain import contact_frame, periodic_shift, phi_numpy

SLIP_TAU = (0.25, 0.75)  # points inside each interval where contact slip is checked

# residual family -> tolerance attribute of VerifyConfig
FAMILIES = {
    "collocation": "defect", "dynamics": "dynamics", "contact_position": "contact_position",
    "contact_velocity": "contact_velocity", "contact_acceleration": "contact_acceleration",
    "guard_velocity": "contact_velocity", "normal_force": "force", "friction_cone": "force",
    "inactive_force": "force", "swing_clearance": "clearance", "impact_momentum": "impact",
    "impact_impulse": "force", "boundary_continuity": "periodic", "periodicity": "periodic",
    "limits": "force", "energy": "energy",
}


@dataclass
class Verification:
    residuals: Dict[str, float]  # worst residual per family (>= 0)
    passed: Dict[str, bool]
    metrics: Dict[str, float] = field(default_factory=dict)

    @property
    def verified(self) -> bool:
        return all(self.passed.values())

    @property
    def failed_families(self):
        return [k for k, ok in self.passed.items() if not ok]


def _worst(values) -> float:
    arr = np.asarray(values, dtype=float)
    return float(np.max(arr)) if arr.size else 0.0


def verify_trajectory(cfg: Config, traj: Dict[str, np.ndarray],
                      geom: RobotGeometry | None = None) -> Verification:
    """Recompute every residual family of a trajectory (see :func:`pipeline.solve.solve`).

    ``traj`` holds node arrays ``q, dq, ddq, u, lam_n, lam_tm, lam_tp`` ([nodes x n]),
    ``imp_t, imp_n`` ([contacts x domains], impulse into each domain) and ``dt`` ([1 x
    domains], s per interval). Contacts are in the schedule's order.
    """
    geom = geom or build_geometry(cfg.robot)
    npm = NumpyModel(geom)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    tol = cfg.verify
    f = cfg.formulation
    terr = cfg.terrain
    # forces are stored in the formulation's frame; friction is checked in the physical one
    tangent, normal = contact_frame(terr, f.friction_frame)
    t_phys, n_phys = contact_frame(terr, FrictionFrame.terrain)
    mu = terr.friction
    contacts = list(sched.contacts)
    c_model = [[c.name for c in geom.contacts].index(c) for c in contacts]
    counts = sched.node_counts
    starts = np.cumsum([0] + counts[:-1])
    q, dq, ddq, u = traj["q"], traj["dq"], traj["ddq"], traj["u"]
    lam_n, lam_t = traj["lam_n"], traj["lam_tp"] - traj["lam_tm"]
    dt = np.asarray(traj["dt"], dtype=float).ravel()
    N = q.shape[0]
    res: Dict[str, list] = {k: [] for k in FAMILIES}
    metrics: Dict[str, float] = {}

    # node-wise quantities
    dyn = []
    contact_state = []
    for j in range(N):
        D, h = npm.dynamics(q[j], dq[j])
        P, J, Jd = npm.contacts(q[j], dq[j])
        Jsel, Psel, Jdsel = J[c_model], P[c_model], Jd[c_model]
        force = np.outer(lam_t[j], tangent) + np.outer(lam_n[j], normal)  # [nc x 2]
        gen = npm.B @ u[j] + np.einsum("cij,ci->j", Jsel, force)
        dyn.append(np.abs(D @ ddq[j] + h - gen))
        vel = np.einsum("cij,j->ci", Jsel, dq[j])
        acc = np.einsum("cij,j->ci", Jsel, ddq[j]) + Jdsel
        height = phi_numpy(terr, Psel[:, 0], Psel[:, 1])
        contact_state.append((height, vel, acc, force))
    res["dynamics"] = [np.max(d) for d in dyn]

    # collocation (eq. 3)
    for n, m in enumerate(counts):
        s = starts[n]
        for i in range((m - 1) // 2):
            k0, km, k1 = s + 2 * i, s + 2 * i + 1, s + 2 * i + 2
            x = [np.concatenate([q[k], dq[k]]) for k in (k0, km, k1)]
            fx = [np.concatenate([dq[k], ddq[k]]) for k in (k0, km, k1)]
            mid = x[1] - 0.5 * (x[0] + x[2]) - dt[n] / 8 * (fx[0] - fx[2])
            end = x[2] - x[0] - dt[n] / 6 * (fx[0] + 4 * fx[1] + fx[2])
            res["collocation"].append(max(np.max(np.abs(mid)), np.max(np.abs(end))))

    # contacts, forces, unilateral conditions
    min_normal, max_cone, min_swing = np.inf, 0.0, np.inf
    for n, m in enumerate(counts):
        for k in range(m):
            j = starts[n] + k
            height, vel, acc, force = contact_state[j]
            for i, c in enumerate(contacts):
                mode = sched.node_mode(n, k, c)
                vt, vn = vel[i] @ tangent, vel[i] @ normal
                if mode is ContactMode.active:
                    f_t, f_n = force[i] @ t_phys, force[i] @ n_phys
                    res["contact_position"].append(abs(height[i]))
                    res["contact_velocity"].append(max(abs(vt), abs(vn)))
                    res["contact_acceleration"].append(np.max(np.abs(
                        [acc[i] @ tangent, acc[i] @ normal])))
                    res["normal_force"].append(max(0.0, -f_n))
                    res["friction_cone"].append(max(0.0, abs(f_t) - mu * f_n))
                    min_normal = min(min_normal, f_n)
                    if f_n > 1e-6:
                        max_cone = max(max_cone, abs(f_t) / f_n)
                else:
                    res["inactive_force"].append(max(abs(lam_n[j, i]), abs(lam_t[j, i])))
                    if mode is ContactMode.guard:
                        res["contact_position"].append(abs(height[i]))
                        res["guard_velocity"].append(max(0.0, vn))
                    elif not (k == 0 and sched.prev_domain_mode(n, c) is not
                              ContactMode.inactive):
                        # (a contact that has just lifted off sits at Phi ~ 0; its drift is
                        # checked as contact_position at the node before)
                        res["swing_clearance"].append(max(0.0, -height[i]))
                        min_swing = min(min_swing, height[i])

    # boundaries and impacts (eq. 2, 7, 8)
    perm = geom.relabel_permutation(sched.leg_relabel)
    impact_loss = 0.0
    impact_gain = []
    for n in range(sched.n_domains):
        post = starts[n]
        pre = N - 1 if n == 0 else post - 1
        dq_pre = dq[pre][perm] if n == 0 else dq[pre]
        if n == 0:
            res["periodicity"].append(np.max(np.abs(q[post][2:] - q[pre][perm][2:])))
        else:
            res["boundary_continuity"].append(np.max(np.abs(q[post] - q[pre])))
        D, _ = npm.dynamics(q[post], dq[post])
        _, J, _ = npm.contacts(q[post], dq[post])
        imp = np.zeros(geom.nq)
        for i, c in enumerate(contacts):
            Fi = traj["imp_t"][i, n] * tangent + traj["imp_n"][i, n] * normal
            imp += J[c_model[i]].T @ Fi
            active_after = sched.domain_mode(n, c) is ContactMode.active
            res["impact_impulse"].append(max(0.0, -traj["imp_n"][i, n]))
            if not active_after:
                res["impact_impulse"].append(float(np.max(np.abs(Fi))))
        res["impact_momentum"].append(np.max(np.abs(D @ (dq[post] - dq_pre) - imp)))
        T_post = 0.5 * dq[post] @ D @ dq[post]
        T_pre = 0.5 * dq_pre @ D @ dq_pre
        impact_loss += T_pre - T_post
        impact_gain.append(max(0.0, T_post - T_pre))  # an impact cannot create energy

    slope_rate, dz_fixed = periodic_shift(terr)
    com0, _ = npm.com(q[0], dq[0])
    com1, _ = npm.com(q[-1], dq[-1])
    travel = com1[0] - com0[0]
    shift = (q[-1, 1] - q[0, 1]) - slope_rate * (q[-1, 0] - q[0, 0]) - dz_fixed
    res["periodicity"].append(abs(shift))
    if terr.is_stairs:
        res["periodicity"].append(abs(travel - terr.tread))
    else:
        res["periodicity"].append(max(0.0, f.d_min - travel))

    # limits (torques, joints, torso pitch, dt)
    act = list(geom.actuated)
    res["limits"].append(np.max(np.abs(u) - geom.torque_limit[None, :]))
    res["limits"].append(np.max(q[:, act] - geom.q_upper[act]))
    res["limits"].append(np.max(geom.q_lower[act] - q[:, act]))
    pitch = abs(terr.slope) if terr.slope != 0 else f.torso_pitch
    res["limits"].append(np.max(np.abs(q[:, 2])) - pitch)
    res["limits"].append(max(np.max(dt) - f.dt_bounds[1], f.dt_bounds[0] - np.min(dt)))
    res["limits"] = [max(0.0, v) for v in res["limits"]]

    # energy audit and integrated COT on the collocation interpolants
    tau = np.linspace(0.0, 1.0, tol.interpolation_points + 1)
    abs_work = 0.0
    audit = 0.0
    for n, m in enumerate(counts):
        s = starts[n]
        work = 0.0
        contact_work = 0.0
        for i in range((m - 1) // 2):
            k0, km, k1 = s + 2 * i, s + 2 * i + 1, s + 2 * i + 2
            _, dq_t = hermite(q[k0], q[k1], dq[k0], dq[k1], dt[n], tau)
            u_t = quadratic(u[k0], u[km], u[k1], tau)
            power = u_t * dq_t[:, act]
            work += np.trapezoid(power.sum(axis=1), dx=dt[n] / (tau.size - 1))
            abs_work += np.trapezoid(np.abs(power).sum(axis=1), dx=dt[n] / (tau.size - 1))
            # contact forces on (almost) stationary points: Simpson on the three nodes
            cw = []
            for k in (k0, km, k1):
                _, vel, _, force = contact_state[k]
                cw.append(np.sum(force * vel))
            contact_work += dt[n] / 6 * (cw[0] + 4 * cw[1] + cw[2])
        # no slip between the nodes either: contact velocity on the interpolants
        for i in range((m - 1) // 2):
            k0, k1 = 2 * i, 2 * i + 2
            stuck = [ic for ic, c in enumerate(contacts)
                     if sched.node_mode(n, k0, c) is ContactMode.active
                     and sched.node_mode(n, k1, c) is ContactMode.active]
            if not stuck:
                continue
            q_t, dq_t = hermite(q[s + k0], q[s + k1], dq[s + k0], dq[s + k1], dt[n], SLIP_TAU)
            for r in range(len(SLIP_TAU)):
                _, J, _ = npm.contacts(q_t[r], dq_t[r])
                for ic in stuck:
                    v = J[c_model[ic]] @ dq_t[r]
                    res["contact_velocity"].append(max(abs(v @ tangent), abs(v @ normal)))
        T0, V0 = npm.energy(q[s], dq[s])
        T1, V1 = npm.energy(q[s + m - 1], dq[s + m - 1])
        audit += abs((T1 + V1) - (T0 + V0) - work - contact_work)
        metrics[f"work_domain{n + 1}"] = work
    denom = geom.weight * max(travel, 1e-9)
    res["energy"].append(audit / denom)
    res["energy"].append(max(impact_gain) / denom)
    metrics.update({
        "travel": travel, "cot_integrated": abs_work / denom, "energy_residual": audit / denom,
        "impact_loss": impact_loss, "min_normal_force": min_normal,
        "max_friction_ratio": max_cone, "min_swing_height": min_swing,
        "max_swing_height": _max_swing_height(sched, contacts, contact_state, starts, counts),
    })

    residuals = {k: _worst(v) for k, v in res.items()}
    passed = {k: residuals[k] <= getattr(tol, FAMILIES[k]) for k in FAMILIES}
    return Verification(residuals, passed, metrics)


def _max_swing_height(sched, contacts, contact_state, starts, counts) -> float:
    """Highest Phi reached by the swing foot's toe during the step (clearance), m."""
    best = 0.0
    for n, m in enumerate(counts):
        for k in range(m):
            height = contact_state[starts[n] + k][0]
            for i, c in enumerate(contacts):
                if sched.point_of(c) == "toe" and sched.node_mode(n, k, c) is ContactMode.inactive:
                    best = max(best, float(height[i]))
    return best
