"""The hybrid trajectory optimization NLP (eq. 3-15), assembled from named blocks.

Every node of every domain carries the same variables (q, qdot, qddot, u, the contact
variables lambda_n, lambda_t^-, lambda_t^+, gamma_t, gamma_n of all four contact points,
and positive/negative power slacks) and the same rows; what distinguishes an active
contact from an inactive one or a guard is only the bounds, read from
:meth:`pipeline.schedule.ContactSchedule.node_bounds`. Variable and row blocks are kept by
name so that any of them can be read back (``Problem.unpack``, ``Problem.row_slices``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Dict, List, Tuple

import casadi as ca
import numpy as np

from pipeline.collocation import hs_defects, simpson_weights
from pipeline.config import Config
from pipeline.model import Model, build_model
from pipeline.robot import RobotGeometry, build_geometry
from pipeline.schedule import ContactSchedule
from pipeline.terrain import contact_frame, periodic_shift, phi

INF = math.inf

# Variable blocks per node (name -> rows); contact blocks have one row per contact point.
NODE_BLOCKS = ("q", "dq", "ddq", "u", "lam_n", "lam_tm", "lam_tp", "gam_t", "gam_n",
               "pow_pos", "pow_neg")


@dataclass
class Block:
    name: str
    shape: Tuple[int, int]
    offset: int
    lb: np.ndarray
    ub: np.ndarray

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


@dataclass
class Problem:
    """A built NLP: CasADi expressions, bounds, and the map back to named blocks.

    ``x``, ``lbx``, ``ubx`` are in NLP (scaled) units; ``pack``/``unpack`` convert.
    """

    cfg: Config
    geom: RobotGeometry
    model: Model
    schedule: ContactSchedule
    x: ca.SX  # or ca.MX (solver.build)
    f: ca.SX
    g: ca.SX
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    blocks: Dict[str, Block]
    row_slices: Dict[str, List[slice]]
    objective_terms: ca.Function  # x -> (cot, reg_acc, reg_du)
    node_domain: np.ndarray  # domain index of each global node
    node_local: np.ndarray  # node index within its domain
    domain_start: List[int]  # global index of each domain's first node
    scale: np.ndarray  # physical variable = scale * NLP variable
    build_s: float = 0.0
    info: Dict[str, float] = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return int(self.node_domain.size)

    def unpack(self, xv) -> Dict[str, np.ndarray]:
        """Split an NLP primal vector into named physical arrays (nodes blocks: [nodes x rows])."""
        xv = np.asarray(xv, dtype=float).ravel() * self.scale
        out = {}
        for name, b in self.blocks.items():
            arr = xv[b.offset:b.offset + b.size].reshape(b.shape, order="F")
            out[name] = arr.T.copy() if name in NODE_BLOCKS else arr.copy()
        return out

    def pack(self, arrays: Dict[str, np.ndarray]) -> np.ndarray:
        xv = np.zeros(self.x.shape[0])
        for name, b in self.blocks.items():
            arr = np.asarray(arrays[name], dtype=float)
            arr = arr.T if name in NODE_BLOCKS else arr
            xv[b.offset:b.offset + b.size] = arr.reshape(-1, order="F")
        return xv / self.scale

    def row_values(self, gv) -> Dict[str, np.ndarray]:
        gv = np.asarray(gv, dtype=float).ravel()
        return {k: np.concatenate([gv[s] for s in v]) for k, v in self.row_slices.items()}


class _Builder:
    def __init__(self):
        self.blocks: Dict[str, Block] = {}
        self.size = 0
        self.rows: List[ca.SX] = []
        self.lbg: List[np.ndarray] = []
        self.ubg: List[np.ndarray] = []
        self.row_slices: Dict[str, List[slice]] = {}
        self.n_rows = 0

    def variable(self, name: str, shape: Tuple[int, int], lb, ub) -> None:
        lb = np.broadcast_to(np.asarray(lb, dtype=float), shape).copy()
        ub = np.broadcast_to(np.asarray(ub, dtype=float), shape).copy()
        self.blocks[name] = Block(name, shape, self.size, lb, ub)
        self.size += shape[0] * shape[1]

    def row(self, name: str, expr, lb, ub) -> None:
        expr = ca.vec(expr) if not isinstance(expr, (int, float)) else ca.SX(expr)
        n = expr.shape[0]
        self.rows.append(expr)
        self.lbg.append(np.broadcast_to(np.asarray(lb, dtype=float), (n,)).copy())
        self.ubg.append(np.broadcast_to(np.asarray(ub, dtype=float), (n,)).copy())
        self.row_slices.setdefault(name, []).append(slice(self.n_rows, self.n_rows + n))
        self.n_rows += n


def build_problem(cfg: Config) -> Problem:
    """Assemble the NLP of eq. 12 for one (robot, terrain, schedule, formulation)."""
    t0 = time.perf_counter()
    geom = build_geometry(cfg.robot)
    model = build_model(geom)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    f = cfg.formulation
    terrain = cfg.terrain
    contacts = list(sched.contacts)
    c_index = [model.contact_index(c) for c in contacts]  # schedule order -> model order
    nc, nq, nu = len(contacts), geom.nq, geom.nu
    nd = sched.n_domains
    counts = sched.node_counts
    N = sum(counts)
    domain_start = list(np.cumsum([0] + counts[:-1]))
    node_domain = np.concatenate([np.full(m, n) for n, m in enumerate(counts)])
    node_local = np.concatenate([np.arange(m) for m in counts])
    tangent, normal = contact_frame(terrain, f.friction_frame)
    mu = terrain.friction

    # clearance node: the middle of the configured domain (swing contacts lifted)
    clearance_node = None
    if f.clearance > 0:
        n_c = [d.name for d in sched.domains].index(f.clearance_domain)
        clearance_node = (n_c, int(round(f.clearance_at * (counts[n_c] - 1))))

    # ------------------------------------------------------------ variables and bounds
    b = _Builder()
    pitch = abs(terrain.slope) if terrain.slope != 0.0 else f.torso_pitch  # Sec. V-A
    q_lb = geom.q_lower.copy()
    q_ub = geom.q_upper.copy()
    q_lb[:2], q_ub[:2] = -5.0, 5.0
    q_lb[2], q_ub[2] = -pitch, pitch
    dq_lim = np.full(nq, geom.joint_velocity)
    dq_lim[:3] = [5.0, 5.0, 5.0]
    b.variable("q", (nq, N), q_lb[:, None], q_ub[:, None])
    b.variable("dq", (nq, N), -dq_lim[:, None], dq_lim[:, None])
    b.variable("ddq", (nq, N), -INF, INF)
    b.variable("u", (nu, N), -geom.torque_limit[:, None], geom.torque_limit[:, None])

    bounds = [[[sched.node_bounds(n, k, c, f, clearance_node) for c in contacts]
               for k in range(counts[n])] for n in range(nd)]

    def node_array(attr: str, side: int) -> np.ndarray:
        out = np.zeros((nc, N))
        for n in range(nd):
            for k in range(counts[n]):
                for i in range(nc):
                    out[i, domain_start[n] + k] = getattr(bounds[n][k][i], attr)[side]
        return out

    b.variable("lam_n", (nc, N), node_array("force_n", 0), node_array("force_n", 1))
    b.variable("lam_tm", (nc, N), node_array("force_t", 0), node_array("force_t", 1))
    b.variable("lam_tp", (nc, N), node_array("force_t", 0), node_array("force_t", 1))
    b.variable("gam_t", (nc, N), node_array("gamma_t", 0), node_array("gamma_t", 1))
    b.variable("gam_n", (nc, N), node_array("gamma_n", 0), node_array("gamma_n", 1))
    b.variable("pow_pos", (nu, N), 0.0, INF)
    b.variable("pow_neg", (nu, N), 0.0, INF)
    imp = [[sched.impulse_bounds(n, c, f) for c in contacts] for n in range(nd)]
    b.variable("imp_t", (nc, nd), np.array([[imp[n][i].impulse_t[0] for n in range(nd)]
                                             for i in range(nc)]),
               np.array([[imp[n][i].impulse_t[1] for n in range(nd)] for i in range(nc)]))
    b.variable("imp_n", (nc, nd), np.array([[imp[n][i].impulse_n[0] for n in range(nd)]
                                             for i in range(nc)]),
               np.array([[imp[n][i].impulse_n[1] for n in range(nd)] for i in range(nc)]))
    b.variable("dt", (1, nd), f.dt_bounds[0], f.dt_bounds[1])
    # Step length d as a variable: its bound d >= d_min (eq. 8) then holds at every IPOPT
    # iterate, so the COT's 1/d (eq. 11) is never singular or negative on the way.
    if terrain.is_stairs:
        b.variable("step", (1, 1), terrain.tread, terrain.tread)
    else:
        b.variable("step", (1, 1), f.d_min, INF)

    # Variable scaling: the NLP's variables are x_nlp = x / scale, so that forces (~m g),
    # torques (~tens of N m), accelerations and time steps (~0.01 s) are all O(1) for IPOPT.
    scale = np.ones(b.size)
    if f.scale_variables:
        typical = {"step": 0.3, "ddq": 10.0, "u": 20.0, "lam_n": 0.5 * geom.weight,
                   "lam_tm": 0.1 * geom.weight, "lam_tp": 0.1 * geom.weight,
                   "pow_pos": 20.0, "pow_neg": 20.0, "dt": 0.02}
        for name, blk in b.blocks.items():
            scale[blk.offset:blk.offset + blk.size] = typical.get(name, 1.0)
    # The graph: "sx" is the whole NLP as one SX expression graph (CasADi builds the
    # derivatives by source transformation; fastest to evaluate without compiling);
    # "mx" is the straightforward build, one MX graph calling the node function once per
    # node; "mapped" calls each per-node and per-interval function once, mapped over all
    # nodes (Function.map), so that derivatives come from small functions and the graph
    # is small enough to compile (solver.jit).
    build = cfg.solver.build
    sym = ca.SX if build == "sx" else ca.MX
    x = sym.sym("x", b.size)
    x_phys = x * ca.DM(scale)

    def view(name):
        blk = b.blocks[name]
        return ca.reshape(x_phys[blk.offset:blk.offset + blk.size], blk.shape[0], blk.shape[1])

    V = {name: view(name) for name in b.blocks}
    t_vec = ca.DM(tangent)
    n_vec = ca.DM(normal)

    # ------------------------------------------------------------ node rows
    # One symbolic node function, called at every node: the generalized contact rows
    # are identical everywhere; only their bounds differ (Sec. IV-A).
    qs, dqs, ddqs = ca.SX.sym("q", nq), ca.SX.sym("dq", nq), ca.SX.sym("ddq", nq)
    us = ca.SX.sym("u", nu)
    ln, ltm, ltp = ca.SX.sym("ln", nc), ca.SX.sym("ltm", nc), ca.SX.sym("ltp", nc)
    gt, gn = ca.SX.sym("gt", nc), ca.SX.sym("gn", nc)
    pp, pn = ca.SX.sym("pp", nu), ca.SX.sym("pn", nu)
    D, h = model.dynamics(qs, dqs)
    P, J, Jd = model.contacts(qs, dqs)
    generalized_force = ca.mtimes(ca.DM(model.B), us)
    acc_t, acc_n, vel_t, vel_n, heights = [], [], [], [], []
    for i, ci in enumerate(c_index):
        Jc = J[2 * ci:2 * ci + 2, :]
        force = t_vec * (ltp[i] - ltm[i]) + n_vec * ln[i]
        generalized_force += ca.mtimes(Jc.T, force)
        a = ca.mtimes(Jc, ddqs) + Jd[2 * ci:2 * ci + 2]
        v = ca.mtimes(Jc, dqs)
        acc_t.append(ca.dot(t_vec, a))
        acc_n.append(ca.dot(n_vec, a))
        vel_t.append(gt[i] - ca.dot(t_vec, v))
        vel_n.append(gn[i] - ca.dot(n_vec, v))
        heights.append(phi(terrain, P[0, ci], P[1, ci]))
    dq_act = dqs[list(geom.actuated)]
    node_fn = ca.Function(
        "node_rows", [qs, dqs, ddqs, us, ln, ltm, ltp, gt, gn, pp, pn],
        [ca.mtimes(D, ddqs) + h - generalized_force,  # eq. 1 / 4, first line
         ca.vertcat(*acc_t, *acc_n),  # eq. 4, second line: J qddot + Jdot qdot = 0
         ca.vertcat(*vel_t, *vel_n),  # eq. 13-15: gamma - J qdot = 0
         ca.vertcat(*heights),  # eq. 13-16: Phi(q)
         mu * ln - ltm - ltp,  # eq. 13-15: mu lambda_n - lambda^- - lambda^+
         pp - pn - us * dq_act])  # power slacks: p+ - p- = u qdot (smooth |.|, eq. 9)

    lb_acc = np.concatenate([node_array("accel_t", 0), node_array("accel_n", 0)])
    ub_acc = np.concatenate([node_array("accel_t", 1), node_array("accel_n", 1)])
    lb_phi, ub_phi = node_array("phi", 0), node_array("phi", 1)
    lb_fr, ub_fr = node_array("friction", 0), node_array("friction", 1)
    node_args = [V[k] for k in ("q", "dq", "ddq", "u", "lam_n", "lam_tm", "lam_tp", "gam_t",
                                "gam_n", "pow_pos", "pow_neg")]
    if build == "mapped":
        dyn, acc, vel, hgt, fric, powr = node_fn.map(N)(*node_args)
        colmajor = {"order": "F"}
        b.row("dynamics", dyn, 0.0, 0.0)
        b.row("contact_acceleration", acc, lb_acc.reshape(-1, **colmajor),
              ub_acc.reshape(-1, **colmajor))
        b.row("contact_velocity", vel, 0.0, 0.0)
        b.row("contact_position", hgt, lb_phi.reshape(-1, **colmajor),
              ub_phi.reshape(-1, **colmajor))
        b.row("friction", fric, lb_fr.reshape(-1, **colmajor), ub_fr.reshape(-1, **colmajor))
        b.row("power", powr, 0.0, 0.0)
    else:
        for j in range(N):
            dyn, acc, vel, hgt, fric, powr = node_fn(*[a[:, j] for a in node_args])
            b.row("dynamics", dyn, 0.0, 0.0)
            b.row("contact_acceleration", acc, lb_acc[:, j], ub_acc[:, j])
            b.row("contact_velocity", vel, 0.0, 0.0)
            b.row("contact_position", hgt, lb_phi[:, j], ub_phi[:, j])
            b.row("friction", fric, lb_fr[:, j], ub_fr[:, j])
            b.row("power", powr, 0.0, 0.0)

    # ------------------------------------------------------------ collocation (eq. 3)
    dts = V["dt"]
    intervals = [(n, domain_start[n] + 2 * i) for n in range(nd)
                 for i in range(sched.domains[n].intervals)]
    if build == "mapped":
        xs_ = [ca.SX.sym(f"x{k}", 2 * nq) for k in range(3)]
        fs_ = [ca.SX.sym(f"f{k}", 2 * nq) for k in range(3)]
        hs_ = ca.SX.sym("h")
        hs_fn = ca.Function("hs_defects", [*xs_, *fs_, hs_], list(hs_defects(*xs_, *fs_, hs_)))
        X = ca.vertcat(V["q"], V["dq"])
        F = ca.vertcat(V["dq"], V["ddq"])
        k0 = [k for _, k in intervals]
        cols = [[k + o for k in k0] for o in (0, 1, 2)]
        H = ca.horzcat(*[dts[n] for n, _ in intervals])
        mid, end = hs_fn.map(len(intervals))(*[X[:, c] for c in cols], *[F[:, c] for c in cols],
                                             H)
        b.row("collocation_mid", mid, 0.0, 0.0)
        b.row("collocation_end", end, 0.0, 0.0)
    else:
        for n, k0 in intervals:
            km, k1 = k0 + 1, k0 + 2
            xs = [ca.vertcat(V["q"][:, k], V["dq"][:, k]) for k in (k0, km, k1)]
            fs = [ca.vertcat(V["dq"][:, k], V["ddq"][:, k]) for k in (k0, km, k1)]
            mid, end = hs_defects(xs[0], xs[1], xs[2], fs[0], fs[1], fs[2], dts[n])
            b.row("collocation_mid", mid, 0.0, 0.0)
            b.row("collocation_end", end, 0.0, 0.0)

    # ------------------------------------------------------------ boundaries (eq. 7, 8)
    perm = geom.relabel_permutation(sched.leg_relabel)
    slope_rate, dz_fixed = periodic_shift(terrain)
    q_start, q_end = V["q"][:, 0], V["q"][:, N - 1]
    dq_end = V["dq"][:, N - 1]
    # the impact row as one SX function (exact sparsity in every build)
    qp, dqp, dqm = ca.SX.sym("q_post", nq), ca.SX.sym("dq_post", nq), ca.SX.sym("dq_pre", nq)
    it_, in_ = ca.SX.sym("imp_t", nc), ca.SX.sym("imp_n", nc)
    D_post, _ = model.dynamics(qp, dqp)
    _, J_post, _ = model.contacts(qp, dqp)
    impulse = ca.SX.zeros(nq)
    for i, ci in enumerate(c_index):
        impulse += ca.mtimes(J_post[2 * ci:2 * ci + 2, :].T, t_vec * it_[i] + n_vec * in_[i])
    # D(q+) (qdot+ - qdot-) - J^T dF = 0; D(q-) = D(q+) since q+ = q- (eq. 2, 7)
    impact_fn = ca.Function("impact_momentum", [qp, dqp, dqm, it_, in_],
                            [ca.mtimes(D_post, dqp - dqm) - impulse])
    for n in range(nd):
        post = domain_start[n]
        pre = N - 1 if n == 0 else post - 1
        q_post, dq_post = V["q"][:, post], V["dq"][:, post]
        if n == 0:  # periodic wrap with relabelling R (eq. 8)
            q_pre_mapped = q_end[list(perm)]
            dq_pre_mapped = dq_end[list(perm)]
            b.row("periodic_q", q_post[2:] - q_pre_mapped[2:], 0.0, 0.0)
        else:
            dq_pre_mapped = V["dq"][:, pre]
            b.row("boundary_q", q_post - V["q"][:, pre], 0.0, 0.0)
        b.row("impact_momentum", impact_fn(q_post, dq_post, dq_pre_mapped, V["imp_t"][:, n],
                                           V["imp_n"][:, n]), 0.0, 0.0)

    com_start, _ = model.com(q_start, V["dq"][:, 0])
    com_end, _ = model.com(q_end, dq_end)
    # eq. 8: x_com(q_end) - x_com(q_start) = d, with d >= d_min by bounds (stairs: d = tread)
    travel = V["step"][0, 0]
    b.row("periodic_travel", com_end[0] - com_start[0] - travel, 0.0, 0.0)
    # the periodic shift follows the terrain: dz = dx tan(alpha) (+ one riser on stairs)
    b.row("periodic_shift", (q_end[1] - q_start[1]) - slope_rate * (q_end[0] - q_start[0]),
          dz_fixed, dz_fixed)
    step_time = 0
    for n in range(nd):
        step_time += sched.domains[n].intervals * dts[n]
    # rows that a formulation may not need keep their place with free bounds, so that every
    # formulation has the same rows and only bounds differ
    b.row("speed", travel / step_time, -INF if f.min_speed is None else f.min_speed, INF)
    b.row("step_time", step_time, f.step_time[0] if f.step_time[0] > 0 else -INF,
          f.step_time[1])
    p0, _, _ = model.contacts(q_start, V["dq"][:, 0])
    toe_x = p0[0, model.contact_index(sched.stance_toe())]
    b.row("origin", toe_x, 0.0 if f.pin_origin else -INF, 0.0 if f.pin_origin else INF)

    # ------------------------------------------------------------ cost (eq. 9-11)
    # eq. 9-10 per domain: Simpson weights times Delta t_n (vectorized over the nodes)
    energy = 0
    reg_acc = 0
    reg_du = 0
    node_power = ca.sum1(V["pow_pos"] + V["pow_neg"])  # 1 x N, W
    node_acc = ca.sum1(V["ddq"] ** 2)  # 1 x N
    for n in range(nd):
        s, m = domain_start[n], counts[n]
        w = ca.DM(simpson_weights(m, 1.0))
        energy += dts[n] * ca.mtimes(node_power[:, s:s + m], w)
        reg_acc += dts[n] * ca.mtimes(node_acc[:, s:s + m], w)
        u_dom = V["u"][:, s:s + m]
        reg_du += ca.sumsqr(u_dom[:, 1:] - u_dom[:, :-1]) / (0.5 * dts[n])
    cot = energy / (geom.weight * travel)
    reg_acc_w = f.reg_acceleration * reg_acc
    reg_du_w = f.reg_torque_rate * reg_du
    objective = cot + reg_acc_w + reg_du_w
    terms = ca.Function("objective_terms", [x], [cot, reg_acc_w, reg_du_w, travel, step_time],
                        ["x"], ["cot", "reg_acc", "reg_du", "travel", "step_time"])

    g = ca.vertcat(*b.rows)
    lbx = np.concatenate([blk.lb.reshape(-1, order="F") for blk in b.blocks.values()]) / scale
    ubx = np.concatenate([blk.ub.reshape(-1, order="F") for blk in b.blocks.values()]) / scale
    prob = Problem(cfg=cfg, geom=geom, model=model, schedule=sched, x=x, f=objective, g=g,
                   lbx=lbx, ubx=ubx, lbg=np.concatenate(b.lbg), ubg=np.concatenate(b.ubg),
                   blocks=b.blocks, row_slices=b.row_slices, objective_terms=terms,
                   node_domain=node_domain, node_local=node_local, domain_start=domain_start,
                   scale=scale)
    prob.build_s = time.perf_counter() - t0
    fixed = lbx == ubx
    prob.info = {"n_variables": int(b.size), "n_fixed_variables": int(fixed.sum()),
                 "n_constraints": int(g.shape[0]),
                 "n_equality": int(np.sum(prob.lbg == prob.ubg)),
                 "n_inequality": int(np.sum((prob.lbg != prob.ubg)
                                            & (np.isfinite(prob.lbg) | np.isfinite(prob.ubg)))),
                 "n_free_rows": int(np.sum(~np.isfinite(prob.lbg) & ~np.isfinite(prob.ubg)))}
    return prob
