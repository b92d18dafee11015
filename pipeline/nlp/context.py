"""What every block of the NLP reads: the robot, its model, the schedule and one node's symbols."""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Dict, FrozenSet, List, Optional, Tuple

import casadi as ca
import numpy as np

from pipeline.config import Config, FormulationConfig, TerrainConfig
from pipeline.model import Model, build_model
from pipeline.names import BY_NAME, NC, NODE_BLOCKS, NQ, NU, NUG, ONE
from pipeline.nlp.builder import RowNames, row_names
from pipeline.robot import RobotGeometry, build_geometry
from pipeline.schedule import BoundaryImpulseBounds, ContactSchedule, NodeContactBounds
from pipeline.terrain import contact_frame


@dataclass
class NodeSymbols:
    """The variables of one node as SX symbols (by block name), and the model's terms at them.

    ``D``, ``h`` are the mass matrix and C qdot + G; ``P``, ``J``, ``Jdot_qdot`` the contact
    positions, Jacobians and Jdot qdot of every model contact (eq. 1, 4). Built once, so
    that every node row shares the same expressions.
    """

    sym: Dict[str, ca.SX]
    D: ca.SX
    h: ca.SX
    P: ca.SX
    J: ca.SX
    Jdot_qdot: ca.SX

    def __getitem__(self, name: str) -> ca.SX:
        return self.sym[name]


@dataclass
class Context:
    """The fixed data of one NLP (see :meth:`from_config`); blocks only read it."""

    cfg: Config
    f: FormulationConfig  # cfg.terrain_formulation, merged once (band: its stage's rows only)
    # the optional row families of the stage (pipeline.method.Stage.rows): torque_rate,
    # acceleration_band
    rows: FrozenSet[str]
    geom: RobotGeometry
    model: Model
    schedule: ContactSchedule
    contacts: List[str]  # schedule order: the rows of every contact block
    c_index: List[int]  # schedule order -> model contact index
    tangent: np.ndarray  # contact frame (eq. 13-15)
    normal: np.ndarray
    clearance_node: Optional[Tuple[int, int]]
    node_bounds: List[List[NodeContactBounds]]  # [global node][contact]
    impulse_bounds: List[List[BoundaryImpulseBounds]]  # [domain][contact]
    node: NodeSymbols

    @classmethod
    def from_config(cls, cfg: Config, rows: FrozenSet[str]) -> "Context":
        """The context of the NLP of ``cfg`` (a stage's configuration) with the optional
        row families ``rows``."""
        geom = build_geometry(cfg.robot)
        model = build_model(geom)
        sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
        f = cfg.terrain_formulation
        if "acceleration_band" not in rows:
            f = replace(f, acceleration_band=None)
        contacts = list(sched.contacts)
        tangent, normal = contact_frame(cfg.terrain, f.friction_frame)
        clearance = sched.clearance_node(f)
        node_bounds = [[sched.node_bounds(n, k, c, f, clearance) for c in contacts]
                       for n, k in zip(sched.node_domain, sched.node_local)]
        impulse_bounds = [[sched.impulse_bounds(n, c, f) for c in contacts]
                          for n in range(sched.n_domains)]
        return cls(cfg, f, rows, geom, model, sched, contacts,
                   [model.contact_index(c) for c in contacts],
                   tangent, normal, clearance, node_bounds, impulse_bounds,
                   _node_symbols(model, geom.nq, geom.nu, len(contacts)))

    # ------------------------------------------------------------------ short names
    @property
    def terrain(self) -> TerrainConfig:
        return self.cfg.terrain

    @property
    def dims(self) -> Dict[str, int]:
        """Row and column counts of the variable blocks (keys of :mod:`pipeline.names`)."""
        return {"nq": self.geom.nq, "nu": self.geom.nu, "n_contacts": len(self.contacts),
                "n_nodes": self.schedule.n_nodes, "n_domains": self.schedule.n_domains,
                "n_intervals": len(self.schedule.intervals),
                "nu_quadrature": self.geom.nu * self.f.cot_quadrature_points}

    @property
    def joints(self) -> List[str]:
        """The actuated joints' coordinate names, in the order of u."""
        return [self.geom.coord_names[i] for i in self.geom.actuated]

    def row_names(self, rows: str) -> RowNames:
        """(item, part) of each row of a block with rows ``rows`` (a row key of
        :mod:`pipeline.names`): coordinates, joints, contacts, or "" for a single row."""
        if rows == NUG:
            return self.quadrature_rows()
        return row_names({NQ: self.geom.coord_names, NU: self.joints, NC: self.contacts,
                          ONE: [""]}[rows])

    def quadrature_rows(self) -> RowNames:
        """(joint, "g<k>") of the nu G Gauss-point rows of an interval: row k nu + j is
        joint j at Gauss point k (the slacks qpow_* and the rows power_quadrature)."""
        return [(j, f"g{k}") for k in range(self.f.cot_quadrature_points) for j in self.joints]

    # ------------------------------------------------------------------ bounds tables
    def contact_bounds(self, attr: str, side: int) -> np.ndarray:
        """[contacts x nodes] array of one side (0 lower, 1 upper) of a NodeContactBounds field."""
        return np.array([[getattr(b[i], attr)[side] for b in self.node_bounds]
                         for i in range(len(self.contacts))]).reshape(len(self.contacts), -1)

    def impulse_bound(self, attr: str, side: int) -> np.ndarray:
        """[contacts x domains] array of one side of a BoundaryImpulseBounds field."""
        return np.array([[getattr(b[i], attr)[side] for b in self.impulse_bounds]
                         for i in range(len(self.contacts))])


def _node_symbols(model: Model, nq: int, nu: int, nc: int) -> NodeSymbols:
    rows = {"nq": nq, "nu": nu, "n_contacts": nc}
    sym = {name: ca.SX.sym(name, rows[BY_NAME[name].rows]) for name in NODE_BLOCKS}
    D, h = model.dynamics(sym["q"], sym["dq"])
    P, J, Jdot_qdot = model.contacts(sym["q"], sym["dq"])
    return NodeSymbols(sym, D, h, P, J, Jdot_qdot)
