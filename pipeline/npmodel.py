"""An independent numpy implementation of the planar dynamics, for verification.

It shares only the body list (:mod:`pipeline.robot`) with the CasADi model and computes
Jacobians geometrically instead of by automatic differentiation: for a point p on a body
below revolute joint j at world position o_j, dp/dq_j = [(p - o_j)_z, -(p - o_j)_x]
(rotation about +y), so that a slip in either implementation shows up as a residual.
"""
from __future__ import annotations

from typing import Dict, Tuple

import numpy as np

from pipeline.robot import RobotGeometry


def _rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s], [-s, c]])


class NumpyModel:
    """Point kinematics, D(q), h(q, qdot) = C qdot + G, contact Jacobians (eq. 1)."""

    def __init__(self, geom: RobotGeometry):
        self.geom = geom
        self.nq = geom.nq
        self.B = np.zeros((geom.nq, geom.nu))
        for j, i in enumerate(geom.actuated):
            self.B[i, j] = 1.0

    def _frames(self, q: np.ndarray) -> Dict[str, Tuple[np.ndarray, float, list]]:
        """Body origin, absolute angle and the chain of (q index, joint world position)."""
        frames: Dict[str, Tuple[np.ndarray, float, list]] = {}
        for b in self.geom.bodies:
            if b.parent is None:
                origin = np.array([q[0], q[1]])
                frames[b.name] = (origin, q[2], [(2, origin)])
            else:
                p, th, chain = frames[b.parent]
                origin = p + _rot(th) @ np.array(b.joint_origin)
                frames[b.name] = (origin, th + q[b.q_index], chain + [(b.q_index, origin)])
        return frames

    def _point(self, frames, body: str, offset, dq: np.ndarray):
        """Position, Jacobian (2 x nq) and Jdot qdot of a point fixed on ``body``."""
        o, th, chain = frames[body]
        p = o + _rot(th) @ np.asarray(offset, dtype=float)
        J = np.zeros((2, self.nq))
        J[0, 0] = 1.0
        J[1, 1] = 1.0
        for j, oj in chain:
            r = p - oj
            J[:, j] = [r[1], -r[0]]
        v = J @ dq
        jdot = np.zeros(2)
        for j, oj in chain:
            # velocity of the joint position oj: the Jacobian of oj applied to dq
            Jo = np.zeros((2, self.nq))
            Jo[0, 0], Jo[1, 1] = 1.0, 1.0
            for i, oi in chain:
                if i == j:
                    break
                ro = oj - oi
                Jo[:, i] = [ro[1], -ro[0]]
            rdot = v - Jo @ dq
            jdot += dq[j] * np.array([rdot[1], -rdot[0]])
        return p, J, jdot

    def dynamics(self, q: np.ndarray, dq: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """D(q) [nq x nq] and h = C(q, qdot) qdot + G(q) [nq]."""
        frames = self._frames(q)
        D = np.zeros((self.nq, self.nq))
        h = np.zeros(self.nq)
        g = self.geom.gravity
        for b in self.geom.bodies:
            _, J, jdot = self._point(frames, b.name, b.com, dq)
            Jth = np.zeros(self.nq)
            for j, _o in frames[b.name][2]:
                Jth[j] = 1.0
            D += b.mass * J.T @ J + b.inertia * np.outer(Jth, Jth)
            h += b.mass * J.T @ jdot + b.mass * g * J[1]
        return D, h

    def contacts(self, q: np.ndarray, dq: np.ndarray):
        """Per contact point (robot order): positions [nc x 2], J [nc x 2 x nq], Jdot qdot [nc x 2]."""
        frames = self._frames(q)
        ps, Js, jds = [], [], []
        for c in self.geom.contacts:
            p, J, jd = self._point(frames, c.body, c.offset, dq)
            ps.append(p)
            Js.append(J)
            jds.append(jd)
        return np.array(ps), np.array(Js), np.array(jds)

    def com(self, q: np.ndarray, dq: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        frames = self._frames(q)
        p = np.zeros(2)
        v = np.zeros(2)
        for b in self.geom.bodies:
            pb, J, _ = self._point(frames, b.name, b.com, dq)
            p += b.mass * pb
            v += b.mass * J @ dq
        return p / self.geom.mass, v / self.geom.mass

    def energy(self, q: np.ndarray, dq: np.ndarray) -> Tuple[float, float]:
        """Kinetic and potential energy, J."""
        D, _ = self.dynamics(q, dq)
        p, _ = self.com(q, dq)
        return 0.5 * dq @ D @ dq, self.geom.mass * self.geom.gravity * p[1]

    def points(self, q: np.ndarray) -> Dict[str, np.ndarray]:
        """World positions of joints and contact points, for drawing stick figures."""
        frames = self._frames(q)
        out = {name: f[0] for name, f in frames.items()}
        for c in self.geom.contacts:
            o, th, _ = frames[c.body]
            out[c.name] = o + _rot(th) @ np.array(c.offset)
        o, th, _ = frames["torso"]
        out["shoulder"] = o + _rot(th) @ np.array([0.0, self.geom.torso_length])
        return out
