"""MJCF (MuJoCo's model format) of the robot and the terrain, from the same robot config.

The body list of :mod:`pipeline.robot` is written out as a planar MuJoCo model: the torso
carries slide x, slide z and a hinge about +y (the floating base q[0:3]); every other body
hangs from its parent by one hinge about +y, in the order of ``RobotGeometry.bodies``, so
MuJoCo's ``qpos`` is our q. Heel and toe are spheres whose lowest point is the contact
point of the optimization; only they collide, and only with the terrain. Nothing here is
shared with our dynamics code: MuJoCo computes its own mass matrix, bias forces and
contact forces from this file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List

import numpy as np

from pipeline.config import TerrainConfig
from pipeline.robot import RobotGeometry


@dataclass(frozen=True)
class MjcfOptions:
    """Simulation settings written into the MJCF (documented in the README).

    timestep : s. contact_radius : m, of the heel and toe spheres.
    solref : MuJoCo contact (time constant s, damping ratio); stiffer than MuJoCo's default
    0.02 s so that a 33 kg robot sinks only ~1 mm into the ground.
    stairs : number of stair treads generated in front of (and one behind) the start.
    """

    timestep: float = 0.0005
    contact_radius: float = 0.005
    solref: tuple = (0.004, 1.0)
    stairs: int = 30


def _f(v: float) -> str:
    return f"{v:.12g}"


def simulated_height(terrain: TerrainConfig, x, options: MjcfOptions = MjcfOptions()):
    """Height (m) of the MJCF terrain under x: the tilted plane, or the staircase's tread.

    Eq. 17 (:func:`pipeline.terrain.ground_height`) describes one riser on each side of the
    stance tread, enough for one optimized step; the MJCF repeats the treads, so a walk of
    several steps needs this height (e.g. to tell a fall on stairs)."""
    x = np.asarray(x, dtype=float)
    if not terrain.is_stairs:
        return x * math.tan(terrain.slope)
    k = np.clip(np.floor((x - terrain.stair_w_back) / terrain.tread), -1, options.stairs - 1)
    return np.where(k >= 0, k * terrain.stair_height, -terrain.stair_height)


def terrain_geoms(terrain: TerrainConfig, options: MjcfOptions) -> List[str]:
    """Geoms of Phi(q) = 0 (eq. 16): a (tilted) plane, or one box per stair tread."""
    mu = terrain.friction
    common = f'contype="0" conaffinity="1" condim="3" friction="{_f(mu)} 0.005 0.0001" ' \
             f'material="ground"'
    if not terrain.is_stairs:
        # Phi = z - x tan(alpha): a plane through the origin with normal (-sin a, 0, cos a),
        # i.e. the xy plane rotated by -alpha about +y.
        return [f'<geom name="ground" type="plane" size="0 0 0.05" euler="0 {_f(-terrain.slope)} 0" '
                f'{common}/>']
    h, w, back = terrain.stair_height, terrain.tread, terrain.stair_w_back
    depth = 1.0  # m, box height below each tread
    geoms = []
    for k in range(-1, options.stairs):
        top = k * h if k >= 0 else -h  # tread k spans [back + k w, back + (k+1) w]
        x0 = back + k * w
        if k == -1:  # the tread behind the stance tread, long enough for the first steps
            x0, length = back - 2.0, 2.0
        else:
            length = w
        geoms.append(f'<geom name="tread{k + 1}" type="box" pos="{_f(x0 + length / 2)} 0 '
                     f'{_f(top - depth / 2)}" size="{_f(length / 2)} 0.5 {_f(depth / 2)}" '
                     f'{common}/>')
    return geoms


def _actuators(geom: RobotGeometry) -> List[str]:
    """One torque motor per actuated joint, limited to the joint's torque bound (N m)."""
    out = []
    for j, i in enumerate(geom.actuated):
        jn = geom.coord_names[i]
        lim = geom.torque_limit[j]
        out.append(f'    <motor name="{jn}" joint="{jn}" gear="1" ctrllimited="true" '
                   f'ctrlrange="{_f(-lim)} {_f(lim)}"/>')
    return out


def mjcf(geom: RobotGeometry, terrain: TerrainConfig, options: MjcfOptions = MjcfOptions()) -> str:
    """The MJCF text of robot + terrain (angles in radians, y out of the page)."""
    r = options.contact_radius
    children = {b.name: [] for b in geom.bodies}
    for b in geom.bodies:
        if b.parent:
            children[b.parent].append(b)
    contacts = {b.name: [c for c in geom.contacts if c.body == b.name] for b in geom.bodies}

    def inertial(b) -> str:
        # planar motion only needs I_yy; the other two make a valid 3D inertia
        return (f'<inertial pos="{_f(b.com[0])} 0 {_f(b.com[1])}" mass="{_f(b.mass)}" '
                f'diaginertia="{_f(b.inertia)} {_f(b.inertia)} {_f(b.inertia)}"/>')

    leg_rgba = {leg: rgba for leg, rgba in zip(geom.legs, ("0.12 0.47 0.71 1", "1.0 0.5 0.05 1"))}

    def body_xml(b, indent: str) -> List[str]:
        if b.parent is None:
            lines = [f'{indent}<body name="{b.name}" pos="0 0 0">',
                     f'{indent}  <joint name="x" type="slide" axis="1 0 0" limited="false"/>',
                     f'{indent}  <joint name="z" type="slide" axis="0 0 1" limited="false"/>',
                     f'{indent}  <joint name="pitch" type="hinge" axis="0 1 0" limited="false"/>']
            top = geom.torso_length
            lines.append(f'{indent}  <geom type="capsule" fromto="0 0 0 0 0 {_f(top)}" size="0.03" '
                         'contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>')
        else:
            jn = geom.coord_names[b.q_index]
            lo, hi = geom.q_lower[b.q_index], geom.q_upper[b.q_index]
            lines = [f'{indent}<body name="{b.name}" pos="{_f(b.joint_origin[0])} 0 '
                     f'{_f(b.joint_origin[1])}">',
                     f'{indent}  <joint name="{jn}" type="hinge" axis="0 1 0" limited="true" '
                     f'range="{_f(lo)} {_f(hi)}"/>']
            rgba = leg_rgba.get(b.name.rsplit("_", 1)[-1], "0.2 0.4 0.8 1")
            kids = children[b.name]
            end = kids[0].joint_origin if kids else None
            if end is not None:
                lines.append(f'{indent}  <geom type="capsule" fromto="0 0 0 {_f(end[0])} 0 '
                             f'{_f(end[1])}" size="0.02" contype="0" conaffinity="0" '
                             f'rgba="{rgba}"/>')
        lines.append(f"{indent}  {inertial(b)}")
        for c in contacts[b.name]:
            # the sphere's lowest point is the contact point when the sole is level
            lines.append(f'{indent}  <geom name="{c.name}" type="sphere" size="{_f(r)}" '
                         f'pos="{_f(c.offset[0])} 0 {_f(c.offset[1] + r)}" contype="1" '
                         'conaffinity="0" condim="3" rgba="0.9 0.3 0.2 1"/>')
        if contacts[b.name]:
            a, z = contacts[b.name][0].offset, contacts[b.name][-1].offset
            lines.append(f'{indent}  <geom type="capsule" fromto="{_f(a[0])} 0 {_f(a[1] + r)} '
                         f'{_f(z[0])} 0 {_f(z[1] + r)}" size="0.012" contype="0" '
                         f'conaffinity="0" rgba="{rgba}"/>')
        for k in children[b.name]:
            lines += body_xml(k, indent + "  ")
        lines.append(f"{indent}</body>")
        return lines

    actuators = _actuators(geom)
    torso = geom.bodies[0]
    sr = options.solref
    out = [f'<mujoco model="{geom.name}">',
           '  <compiler angle="radian" autolimits="true"/>',
           f'  <option timestep="{_f(options.timestep)}" gravity="0 0 {_f(-geom.gravity)}" '
           'integrator="implicitfast"/>',
           f'  <default><geom solref="{_f(sr[0])} {_f(sr[1])}"/>'
           '<joint damping="0" armature="0"/></default>',
           '  <visual><global offwidth="640" offheight="480"/></visual>',
           '  <asset><texture name="grid" type="2d" builtin="checker" width="512" height="512" '
           'rgb1="0.82 0.82 0.8" rgb2="0.7 0.7 0.68"/>'
           '<material name="ground" texture="grid" texrepeat="8 8" texuniform="true"/></asset>',
           '  <worldbody>',
           '    <light pos="0 -3 4" dir="0 1 -1" directional="true"/>',
           *[f"    {g}" for g in terrain_geoms(terrain, options)],
           *body_xml(torso, "    "),
           '  </worldbody>',
           '  <actuator>', *actuators, '  </actuator>',
           '</mujoco>']
    return "\n".join(out) + "\n"


def ground_normal(terrain: TerrainConfig) -> np.ndarray:
    """Unit normal (x, z) of a ramp (flat and stair treads: (0, 1))."""
    a = terrain.slope
    return np.array([-math.sin(a), math.cos(a)])
