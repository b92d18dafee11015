"""What every check reads: the trajectory, the numpy model and node-wise contact kinematics.

The context is built once per verification. It holds the trajectory's node arrays, the
independent model (:class:`pipeline.npmodel.NumpyModel`, geometric Jacobians), the
schedule (which owns all indexing: nodes, intervals, transitions) and, at every node, the
contact quantities the contact, dynamics and energy checks share.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Dict, List, NamedTuple, Tuple

import numpy as np

from pipeline.config import Config
from pipeline.enums import FrictionFrame
from pipeline.npmodel import NumpyModel
from pipeline.robot import RobotGeometry, build_geometry
from pipeline.schedule import ContactSchedule, Transition, trajectory_node_counts
from pipeline.terrain import contact_frame, phi_numpy


class NodeContacts(NamedTuple):
    """Contact kinematics and forces at one node, contacts in the schedule's order.

    ``J`` [nc x 2 x nq] contact Jacobians; ``height`` [nc] Phi (eq. 16), m; ``vel`` [nc x 2]
    J qdot (x, z), m/s; ``acc`` [nc x 2] J qddot + Jdot qdot (eq. 4), m/s^2; ``force``
    [nc x 2] the contact force (x, z) from lam_n, lam_t in the stored frame, N.
    """

    J: np.ndarray
    height: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    force: np.ndarray


class BoundaryState(NamedTuple):
    """One transition (eq. 2, 7): the pre-boundary velocity in the post domain's labels
    (relabelled by R on the periodic wrap, eq. 8), D(q+) and the contact Jacobians at q+
    (model order), and the kinetic energies before and after (J)."""

    transition: Transition
    dq_pre: np.ndarray
    D: np.ndarray
    J: np.ndarray
    T_pre: float
    T_post: float


@dataclass
class VerifyContext:
    """A trajectory to verify, with the model and schedule it is checked against.

    Node arrays are [nodes x n] (``q, dq, ddq, u, lam_n, lam_t``), impulses [contacts x
    domains] (``imp_t, imp_n``, into each domain), ``dt`` [domains] (s per interval).
    ``tangent, normal`` are the unit vectors of the stored forces' frame (the
    formulation's); ``t_phys, n_phys`` those of the terrain, where friction is physical.
    """

    cfg: Config
    geom: RobotGeometry
    npm: NumpyModel
    sched: ContactSchedule
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    u: np.ndarray
    lam_n: np.ndarray
    lam_t: np.ndarray
    imp_t: np.ndarray
    imp_n: np.ndarray
    dt: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    t_phys: np.ndarray
    n_phys: np.ndarray
    c_model: List[int]  # schedule contact i -> row of the model's contact arrays

    @classmethod
    def build(cls, cfg: Config, traj: Dict[str, np.ndarray],
              geom: RobotGeometry | None = None) -> "VerifyContext":
        geom = geom or build_geometry(cfg.robot)
        nodes = trajectory_node_counts(traj["domain"]) if "domain" in traj else cfg.nodes
        sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, nodes)
        tangent, normal = contact_frame(cfg.terrain, cfg.terrain_formulation.friction_frame)
        t_phys, n_phys = contact_frame(cfg.terrain, FrictionFrame.terrain)
        names = [c.name for c in geom.contacts]
        return cls(cfg=cfg, geom=geom, npm=NumpyModel(geom), sched=sched,
                   q=traj["q"], dq=traj["dq"], ddq=traj["ddq"], u=traj["u"],
                   lam_n=traj["lam_n"], lam_t=traj["lam_tp"] - traj["lam_tm"],
                   imp_t=traj["imp_t"], imp_n=traj["imp_n"],
                   dt=np.asarray(traj["dt"], dtype=float).ravel(),
                   tangent=tangent, normal=normal, t_phys=t_phys, n_phys=n_phys,
                   c_model=[names.index(c) for c in sched.contacts])

    # ------------------------------------------------------------------ indexing
    @property
    def contacts(self) -> Tuple[str, ...]:
        return self.sched.contacts

    @cached_property
    def node_index(self) -> List[Tuple[int, int, int]]:
        """(global node j, domain n, local node k) of every node, in order."""
        return [(j, int(n), int(k)) for j, (n, k) in
                enumerate(zip(self.sched.node_domain, self.sched.node_local))]

    # ------------------------------------------------------------------ shared quantities
    @cached_property
    def nodes(self) -> List[NodeContacts]:
        """Contact kinematics and forces at every node (see :class:`NodeContacts`)."""
        out = []
        for j in range(self.q.shape[0]):
            P, J, Jd = self.npm.contacts(self.q[j], self.dq[j])
            Jsel, Psel, Jdsel = J[self.c_model], P[self.c_model], Jd[self.c_model]
            force = np.outer(self.lam_t[j], self.tangent) + np.outer(self.lam_n[j], self.normal)
            vel = np.einsum("cij,j->ci", Jsel, self.dq[j])
            acc = np.einsum("cij,j->ci", Jsel, self.ddq[j]) + Jdsel
            height = phi_numpy(self.cfg.terrain, Psel[:, 0], Psel[:, 1])
            out.append(NodeContacts(Jsel, height, vel, acc, force))
        return out

    @cached_property
    def boundaries(self) -> List[BoundaryState]:
        """The state on both sides of every transition, in domain order (eq. 2, 7, 8)."""
        perm = self.geom.relabel_permutation(self.sched.leg_relabel)
        out = []
        for tr in self.sched.transitions:
            dq_post = self.dq[tr.post]
            dq_pre = self.dq[tr.pre][perm] if tr.periodic else self.dq[tr.pre]
            D, _ = self.npm.dynamics(self.q[tr.post], dq_post)
            _, J, _ = self.npm.contacts(self.q[tr.post], dq_post)
            out.append(BoundaryState(tr, dq_pre, D, J, 0.5 * dq_pre @ D @ dq_pre,
                                     0.5 * dq_post @ D @ dq_post))
        return out

    @cached_property
    def travel(self) -> float:
        """COM x travel over the step (the step length d of eq. 8), m."""
        com0, _ = self.npm.com(self.q[0], self.dq[0])
        com1, _ = self.npm.com(self.q[-1], self.dq[-1])
        return com1[0] - com0[0]

    @property
    def energy_scale(self) -> float:
        """m g d (J): energies per unit of this are COT-like (eq. 11)."""
        return self.geom.weight * max(self.travel, 1e-9)
