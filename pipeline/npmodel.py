"""An independent numpy implementation of the planar dynamics, for verification.

It shares only the body list (:mod:`pipeline.robot`) with the CasADi model and computes
Jacobians geometrically instead of by automatic differentiation: for a point p on a body
below revolute joint j at world position o_j, dp/dq_j = [(p - o_j)_z, -(p - o_j)_x]
(rotation about +y), so that a slip in either implementation shows up as a residual.
"""
from __future__ import annotations

from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from pipeline.robot import RobotGeometry


def _rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s], [-s, c]])


def _perp(r: np.ndarray) -> np.ndarray:
    """The velocity of r under a unit rate about +y: (r_z, -r_x)."""
    return np.array([r[1], -r[0]])


class Frame(NamedTuple):
    """A body's origin (m), absolute angle (rad), and its chain of joints: q indices, world
    positions (m) and velocities (m/s), and the body's absolute rate (rad/s)."""

    origin: np.ndarray
    angle: float
    joints: List[int]
    positions: List[np.ndarray]
    velocities: List[np.ndarray]
    rate: float


class NumpyModel:
    """Point kinematics, D(q), h(q, qdot) = C qdot + G, contact Jacobians (eq. 1)."""

    def __init__(self, geom: RobotGeometry):
        self.geom = geom
        self.nq = geom.nq
        self.B = np.zeros((geom.nq, geom.nu))
        for j, i in enumerate(geom.actuated):
            self.B[i, j] = 1.0

    def _frames(self, q: np.ndarray, dq: Optional[np.ndarray] = None) -> Dict[str, Frame]:
        """Per body its :class:`Frame` (joint velocities and rate 0 without ``dq``).

        A body's origin sits on its parent, so its velocity is the parent origin's plus the
        parent's absolute rate times perp(o - o_parent), perp(r) = (r_z, -r_x) (rotation
        about +y): each joint's velocity is computed once, not once per point.
        """
        zero = np.zeros(self.nq) if dq is None else dq
        frames: Dict[str, Frame] = {}
        for b in self.geom.bodies:
            if b.parent is None:
                origin = np.array([q[0], q[1]])
                frames[b.name] = Frame(origin, q[2], [2], [origin],
                                       [np.array([zero[0], zero[1]])], zero[2])
            else:
                f = frames[b.parent]
                origin = f.origin + _rot(f.angle) @ np.array(b.joint_origin)
                v = f.velocities[-1] + f.rate * _perp(origin - f.positions[-1])
                frames[b.name] = Frame(origin, f.angle + q[b.q_index], f.joints + [b.q_index],
                                       f.positions + [origin], f.velocities + [v],
                                       f.rate + zero[b.q_index])
        return frames

    def _point(self, frames, body: str, offset, dq: np.ndarray):
        """Position, Jacobian (2 x nq) and Jdot qdot of a point fixed on ``body``.

        Column j of J is perp(p - o_j); Jdot qdot = sum_j qdot_j perp(v_p - v_o_j).
        """
        f = frames[body]
        idx = f.joints
        p = f.origin + _rot(f.angle) @ np.asarray(offset, dtype=float)
        r = p - np.asarray(f.positions)
        J = np.zeros((2, self.nq))
        J[0, 0] = 1.0
        J[1, 1] = 1.0
        J[0, idx] = r[:, 1]
        J[1, idx] = -r[:, 0]
        v = J @ dq
        rdot = v - np.asarray(f.velocities)
        jdot = np.array([dq[idx] @ rdot[:, 1], -(dq[idx] @ rdot[:, 0])])
        return p, J, jdot

    def dynamics(self, q: np.ndarray, dq: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """D(q) [nq x nq] and h = C(q, qdot) qdot + G(q) [nq]."""
        frames = self._frames(q, dq)
        D = np.zeros((self.nq, self.nq))
        h = np.zeros(self.nq)
        g = self.geom.gravity
        for b in self.geom.bodies:
            _, J, jdot = self._point(frames, b.name, b.com, dq)
            Jth = np.zeros(self.nq)
            Jth[frames[b.name].joints] = 1.0
            D += b.mass * J.T @ J + b.inertia * np.outer(Jth, Jth)
            h += b.mass * J.T @ jdot + b.mass * g * J[1]
        return D, h

    def contacts(self, q: np.ndarray, dq: np.ndarray):
        """Per contact point (robot order): positions [nc x 2], J [nc x 2 x nq], Jdot qdot [nc x 2]."""
        frames = self._frames(q, dq)
        ps, Js, jds = [], [], []
        for c in self.geom.contacts:
            p, J, jd = self._point(frames, c.body, c.offset, dq)
            ps.append(p)
            Js.append(J)
            jds.append(jd)
        return np.array(ps), np.array(Js), np.array(jds)

    def com(self, q: np.ndarray, dq: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        frames = self._frames(q, dq)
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
        out = {name: f.origin for name, f in frames.items()}
        for c in self.geom.contacts:
            f = frames[c.body]
            out[c.name] = f.origin + _rot(f.angle) @ np.array(c.offset)
        f = frames["torso"]
        out["shoulder"] = f.origin + _rot(f.angle) @ np.array([0.0, self.geom.torso_length])
        return out
