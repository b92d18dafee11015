"""Robot geometry and inertia as plain data, derived from ``conf/robot/*.yaml``.

One description feeds the CasADi model (:mod:`pipeline.model`), the independent numpy
model (:mod:`pipeline.npmodel`) and the URDF export, so the three cannot drift apart.

Conventions (planar, sagittal x-z plane, y out of the page):
* every angle rotates about +y; a body vector r maps to the world as
  ``R(theta) r`` with ``R = [[cos, sin], [-sin, cos]]`` acting on (x, z) -- the URDF
  convention for ``axis="0 1 0"``. Positive torso pitch leans the torso forward, positive
  hip angle swings the thigh backward, positive knee angle flexes the knee, positive
  ankle angle points the toe down (plantarflexion).
* q = [x, z, pitch, hip_A, knee_A, ankle_A, hip_B, knee_B, ankle_B]: floating base at
  the hip joint, then the joints of leg A and leg B, relative angles.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from pipeline.config import RobotConfig

BASE_COORDS = ("x", "z", "pitch")
JOINTS = ("hip", "knee", "ankle")


@dataclass(frozen=True)
class Body:
    """A rigid link: its joint (q index) sits at ``joint_origin`` in the parent's frame."""

    name: str
    parent: Optional[str]  # None: the floating base
    q_index: Optional[int]  # index of the revolute joint angle in q (None for the torso)
    joint_origin: Tuple[float, float]  # (x, z) in the parent frame, m
    mass: float  # kg
    com: Tuple[float, float]  # (x, z) in the body frame, m
    inertia: float  # kg m^2 about the COM, about y


@dataclass(frozen=True)
class ContactPoint:
    name: str  # e.g. "A_heel"
    body: str
    offset: Tuple[float, float]  # (x, z) in the body frame, m


@dataclass(frozen=True)
class RobotGeometry:
    name: str
    mass: float
    gravity: float
    height: float
    legs: Tuple[str, ...]
    bodies: Tuple[Body, ...]
    contacts: Tuple[ContactPoint, ...]
    coord_names: Tuple[str, ...]
    actuated: Tuple[int, ...]  # q indices of the actuated joints
    q_lower: np.ndarray
    q_upper: np.ndarray
    torque_limit: np.ndarray  # per actuated joint, N m
    joint_velocity: float
    torso_length: float  # hip to shoulder, m (drawing only)
    torque_rate_limit: Optional[np.ndarray] = None  # per actuated joint, N m/s (None: none)

    @property
    def nq(self) -> int:
        return len(self.coord_names)

    @property
    def nu(self) -> int:
        return len(self.actuated)

    @property
    def weight(self) -> float:
        return self.mass * self.gravity

    def body(self, name: str) -> Body:
        return next(b for b in self.bodies if b.name == name)

    def contact(self, name: str) -> ContactPoint:
        return next(c for c in self.contacts if c.name == name)

    def relabel_permutation(self, leg_map: Dict[str, str]) -> np.ndarray:
        """Index permutation P with (R q)[i] = q[P[i]]: swap the legs' joints (eq. 8)."""
        index = {name: i for i, name in enumerate(self.coord_names)}
        perm = []
        for name in self.coord_names:
            if "_" in name:
                joint, leg = name.split("_")
                source = [k for k, v in leg_map.items() if v == leg][0]
                perm.append(index[f"{joint}_{source}"])
            else:
                perm.append(index[name])
        return np.array(perm, dtype=int)

    def ancestors(self, body: str) -> List[Body]:
        """Chain from the torso down to ``body`` (inclusive)."""
        chain = []
        b: Optional[Body] = self.body(body)
        while b is not None:
            chain.append(b)
            b = self.body(b.parent) if b.parent else None
        return chain[::-1]


def build_geometry(cfg: RobotConfig) -> RobotGeometry:
    """Scale the segment fractions (Winter, Table 4.1) to the robot's height and mass."""
    H, M = cfg.height, cfg.mass
    L_torso = cfg.torso.length_frac * H
    L_thigh = cfg.thigh.length_frac * H
    L_shank = cfg.shank.length_frac * H
    L_foot = cfg.foot.length_frac * H
    h_ankle = cfg.ankle_height_frac * H
    heel_x = -cfg.heel_frac * L_foot
    toe_x = (1.0 - cfg.heel_frac) * L_foot
    toe_vec = np.array([toe_x, -h_ankle])  # ankle -> toe: Winter's foot segment axis
    foot_len = float(np.linalg.norm(toe_vec))
    foot_com = cfg.foot.com_frac * toe_vec

    def inertia(seg, length):
        return seg.mass_frac * M * (seg.gyration_frac * length) ** 2

    bodies = [Body("torso", None, None, (0.0, 0.0), cfg.torso.mass_frac * M,
                   (0.0, cfg.torso.com_frac * L_torso), inertia(cfg.torso, L_torso))]
    contacts = []
    coord_names = list(BASE_COORDS)
    for leg in cfg.legs:
        base = len(coord_names)
        coord_names += [f"{j}_{leg}" for j in JOINTS]
        bodies.append(Body(f"thigh_{leg}", "torso", base, (0.0, 0.0), cfg.thigh.mass_frac * M,
                           (0.0, -cfg.thigh.com_frac * L_thigh), inertia(cfg.thigh, L_thigh)))
        bodies.append(Body(f"shank_{leg}", f"thigh_{leg}", base + 1, (0.0, -L_thigh),
                           cfg.shank.mass_frac * M, (0.0, -cfg.shank.com_frac * L_shank),
                           inertia(cfg.shank, L_shank)))
        bodies.append(Body(f"foot_{leg}", f"shank_{leg}", base + 2, (0.0, -L_shank),
                           cfg.foot.mass_frac * M, (float(foot_com[0]), float(foot_com[1])),
                           inertia(cfg.foot, foot_len)))
        contacts.append(ContactPoint(f"{leg}_heel", f"foot_{leg}", (heel_x, -h_ankle)))
        contacts.append(ContactPoint(f"{leg}_toe", f"foot_{leg}", (toe_x, -h_ankle)))

    big = 1e3  # base translations: effectively unbounded, finite for the URDF
    lower = [-big, -big, -np.pi / 2]
    upper = [big, big, np.pi / 2]
    torque = []
    for _ in cfg.legs:
        for lim, tau in ((cfg.hip_limits, cfg.hip_torque), (cfg.knee_limits, cfg.knee_torque),
                         (cfg.ankle_limits, cfg.ankle_torque)):
            lower.append(lim[0])
            upper.append(lim[1])
            torque.append(tau)
    return RobotGeometry(
        name=cfg.name, mass=M, gravity=cfg.gravity, height=H, legs=tuple(cfg.legs),
        bodies=tuple(bodies), contacts=tuple(contacts), coord_names=tuple(coord_names),
        actuated=tuple(range(3, len(coord_names))), q_lower=np.array(lower),
        q_upper=np.array(upper), torque_limit=np.array(torque),
        joint_velocity=cfg.joint_velocity, torso_length=L_torso,
        torque_rate_limit=None if cfg.torque_rise_time is None
        else np.array(torque) / cfg.torque_rise_time)


def urdf(geom: RobotGeometry) -> str:
    """URDF of the robot: planar base as prismatic x, prismatic z, revolute y joints.

    Massless dummy links carry the base joints; contact points are fixed frames
    ``<leg>_heel`` / ``<leg>_toe`` on the feet. Pinocchio and MuJoCo read this file.
    """
    def inertial(mass, com, iyy):
        # ixx, izz are irrelevant for planar motion; give them the same value so that
        # the inertia is physically valid (triangle inequality) for 3D tools.
        return (f'    <inertial><origin xyz="{com[0]:.12g} 0 {com[1]:.12g}"/>'
                f'<mass value="{mass:.12g}"/>'
                f'<inertia ixx="{iyy:.12g}" ixy="0" ixz="0" iyy="{iyy:.12g}" iyz="0" '
                f'izz="{iyy:.12g}"/></inertial>\n')

    eps = 1e-9
    out = [f'<?xml version="1.0"?>\n<robot name="{geom.name}">\n']
    for link in ("world", "base_x", "base_z"):
        out.append(f'  <link name="{link}">\n' + (inertial(eps, (0, 0), eps) if link != "world"
                                                   else "") + "  </link>\n")
    out.append('  <joint name="x" type="prismatic"><parent link="world"/><child link="base_x"/>'
               '<axis xyz="1 0 0"/><limit lower="-1000" upper="1000" effort="0" velocity="100"/>'
               '</joint>\n')
    out.append('  <joint name="z" type="prismatic"><parent link="base_x"/><child link="base_z"/>'
               '<axis xyz="0 0 1"/><limit lower="-1000" upper="1000" effort="0" velocity="100"/>'
               '</joint>\n')
    for b in geom.bodies:
        out.append(f'  <link name="{b.name}">\n' + inertial(b.mass, b.com, b.inertia)
                   + "  </link>\n")
        if b.parent is None:
            parent, jname = "base_z", "pitch"
            lo, hi, effort = -np.pi / 2, np.pi / 2, 0.0
        else:
            parent = b.parent
            jname = geom.coord_names[b.q_index]
            lo, hi = geom.q_lower[b.q_index], geom.q_upper[b.q_index]
            effort = geom.torque_limit[geom.actuated.index(b.q_index)]
        out.append(f'  <joint name="{jname}" type="revolute"><parent link="{parent}"/>'
                   f'<child link="{b.name}"/><origin xyz="{b.joint_origin[0]:.12g} 0 '
                   f'{b.joint_origin[1]:.12g}"/><axis xyz="0 1 0"/><limit lower="{lo:.12g}" '
                   f'upper="{hi:.12g}" effort="{effort:.12g}" velocity="{geom.joint_velocity}"/>'
                   '</joint>\n')
    for c in geom.contacts:
        out.append(f'  <link name="{c.name}"/>\n  <joint name="{c.name}_fixed" type="fixed">'
                   f'<parent link="{c.body}"/><child link="{c.name}"/><origin xyz="'
                   f'{c.offset[0]:.12g} 0 {c.offset[1]:.12g}"/></joint>\n')
    out.append("</robot>\n")
    return "".join(out)


def feet(geom: RobotGeometry) -> List[Tuple[int, int]]:
    """(heel, toe) indices into ``geom.contacts`` of each foot (the contacts on one body)."""
    by_body: Dict[str, Dict[str, int]] = {}
    for i, c in enumerate(geom.contacts):
        by_body.setdefault(c.body, {})[c.name.rsplit("_", 1)[-1]] = i
    return [(points["heel"], points["toe"]) for points in by_body.values()]
