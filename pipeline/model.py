"""Planar rigid-body dynamics of the biped in CasADi SX (eq. 1), and the URDF export.

D(q) qddot + C(q, qdot) qdot + G(q) = B u + J^T lambda                    (eq. 1)

Built from the body list of :mod:`pipeline.robot` by the Lagrangian of point masses with
rotational inertia: D = sum_i m_i J_i^T J_i + I_i J_theta_i^T J_theta_i, and since every
J_theta_i is constant, C qdot = sum_i m_i J_i^T (Jdot_i qdot), G = dV/dq.

Run ``python -m pipeline.model --urdf out.urdf [robot=...]`` to export the URDF.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from typing import Dict, List

import casadi as ca
import numpy as np

from pipeline.robot import RobotGeometry, urdf


def rot(theta):
    """Rotation about +y acting on (x, z) column vectors (see :mod:`pipeline.robot`)."""
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, s), ca.horzcat(-s, c))


@dataclass
class Model:
    """CasADi functions of one robot. All take column vectors; SX inside."""

    geom: RobotGeometry
    dynamics: ca.Function  # (q, dq) -> (D [nq x nq], h = C dq + G [nq])
    contacts: ca.Function  # (q, dq) -> (p [2 x nc], J [2nc x nq], Jdot dq [2nc])
    com: ca.Function  # (q, dq) -> (p_com [2], v_com [2])
    energy: ca.Function  # (q, dq) -> (kinetic, potential) J
    B: np.ndarray  # torque distribution matrix [nq x nu]
    contact_names: List[str]

    @property
    def nq(self) -> int:
        return self.geom.nq

    @property
    def nu(self) -> int:
        return self.geom.nu

    def contact_index(self, name: str) -> int:
        return self.contact_names.index(name)


def body_frames(geom: RobotGeometry, q) -> Dict[str, tuple]:
    """World position (2x1) and absolute angle of every body frame, as SX."""
    frames: Dict[str, tuple] = {}
    for b in geom.bodies:  # parents precede children in the body list
        if b.parent is None:
            frames[b.name] = (ca.vertcat(q[0], q[1]), q[2])
        else:
            p_parent, th_parent = frames[b.parent]
            origin = p_parent + ca.mtimes(rot(th_parent), ca.DM(b.joint_origin))
            frames[b.name] = (origin, th_parent + q[b.q_index])
    return frames


def build_model(geom: RobotGeometry) -> Model:
    """Build the CasADi functions of eq. 1 for a robot geometry."""
    nq = geom.nq
    q = ca.SX.sym("q", nq)
    dq = ca.SX.sym("dq", nq)
    frames = body_frames(geom, q)

    D = ca.SX.zeros(nq, nq)
    cdq = ca.SX.zeros(nq)
    V = 0
    T = 0
    p_com = ca.SX.zeros(2)
    for b in geom.bodies:
        p, th = frames[b.name]
        c = p + ca.mtimes(rot(th), ca.DM(b.com))
        Jc = ca.jacobian(c, q)
        Jth = ca.jacobian(th, q)
        v = ca.mtimes(Jc, dq)
        Jdot_dq = ca.jtimes(v, q, dq)  # d/dt (J) qdot = d(J qdot)/dq qdot
        D += b.mass * ca.mtimes(Jc.T, Jc) + b.inertia * ca.mtimes(Jth.T, Jth)
        cdq += b.mass * ca.mtimes(Jc.T, Jdot_dq)
        V += b.mass * geom.gravity * c[1]
        T += 0.5 * b.mass * ca.dot(v, v) + 0.5 * b.inertia * ca.mtimes(Jth, dq) ** 2
        p_com += b.mass * c
    G = ca.gradient(V, q)
    h = cdq + G
    p_com = p_com / geom.mass
    v_com = ca.jtimes(p_com, q, dq)

    names = [c.name for c in geom.contacts]
    pts, jacs, jdots = [], [], []
    for cp in geom.contacts:
        p, th = frames[cp.body]
        pc = p + ca.mtimes(rot(th), ca.DM(cp.offset))
        J = ca.jacobian(pc, q)
        pts.append(pc)
        jacs.append(J)
        jdots.append(ca.jtimes(ca.mtimes(J, dq), q, dq))

    dynamics = ca.Function("dynamics", [q, dq], [ca.densify(D), h], ["q", "dq"], ["D", "h"])
    contacts = ca.Function("contacts", [q, dq],
                           [ca.horzcat(*pts), ca.vertcat(*jacs), ca.vertcat(*jdots)],
                           ["q", "dq"], ["p", "J", "Jdot_dq"])
    com = ca.Function("com", [q, dq], [p_com, v_com], ["q", "dq"], ["p", "v"])
    energy = ca.Function("energy", [q, dq], [T, V], ["q", "dq"], ["T", "V"])
    B = np.zeros((nq, geom.nu))
    for j, i in enumerate(geom.actuated):
        B[i, j] = 1.0
    return Model(geom, dynamics, contacts, com, energy, B, names)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Export the robot model as URDF.")
    parser.add_argument("--urdf", required=True, help="output path of the URDF file")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. robot=amber3")
    args = parser.parse_args(argv)
    from pipeline.compose import compose
    from pipeline.robot import build_geometry

    cfg = compose(args.overrides)
    text = urdf(build_geometry(cfg.robot))
    with open(args.urdf, "w") as fh:
        fh.write(text)
    print(f"wrote {args.urdf} ({cfg.robot.name}, mass {cfg.robot.mass} kg)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
