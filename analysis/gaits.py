"""A stored gait, ready to draw: its trajectory, configuration and the robot's points per node.

Only stored data are read (``pipeline.store.load_trajectories``); nothing is re-solved.
The geometry is rebuilt from the record's configuration and the kinematics are those of
the numpy model (:class:`pipeline.npmodel.NumpyModel`), so no CasADi is needed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.common import record_config
from pipeline.npmodel import NumpyModel
from pipeline.robot import build_geometry
from pipeline.store import load_trajectories, trajectory_arrays
from pipeline.terrain import ground_height

LOAD_FRACTION = 0.01  # a contact is drawn as loaded above this fraction of m g


class Gait:
    """One stored gait (normally the best of its terrain), with its drawing geometry.

    Parameters
    ----------
    run_dir : path-like
        The run directory (the trajectory is read with ``load_trajectories``).
    record : pandas.Series
        The solve's record (``terrain`` and ``seed`` select the trajectory; its
        configuration gives the geometry, see :func:`analysis.common.record_config`).

    Attributes
    ----------
    frame : pandas.DataFrame
        The stored long trajectory table, in node order.
    arrays : dict of str to numpy.ndarray
        ``trajectory_arrays(frame)``.
    cfg, geom, model
        Configuration, robot geometry and numpy model of the solve.
    t : numpy.ndarray
        Node times (s).
    points : list of dict
        Per node, the model's named points (x, z) (m).
    com : numpy.ndarray
        Centre of mass per node, [nodes x 2] (m).
    loaded : dict of str to numpy.ndarray
        Per contact, nodes whose normal force exceeds ``LOAD_FRACTION`` of m g.

    Raises
    ------
    FileNotFoundError
        If the run holds no valid trajectory for the solve.
    """

    def __init__(self, run_dir: Path, record: pd.Series):
        self.record = record
        self.terrain = str(record["terrain"])
        self.cfg = record_config(record)
        self.geom = build_geometry(self.cfg.robot)
        self.model = NumpyModel(self.geom)
        df = load_trajectories(run_dir, terrain=self.terrain, seeds=[int(record["seed"])])
        if df.empty:
            raise FileNotFoundError(f"no stored trajectory for terrain {self.terrain!r} seed "
                                    f"{int(record['seed'])} under {run_dir}")
        df = df.sort_values(["domain", "node"], kind="stable").reset_index(drop=True)
        self.frame = df
        self.arrays = trajectory_arrays(df)
        self.domain_name = df["domain_name"].to_numpy()
        self.t = self.arrays["t"]
        q = self.arrays["q"]
        self.points = [self.model.points(qk) for qk in q]
        self.com = np.array([self.model.com(qk, np.zeros_like(qk))[0] for qk in q])
        weight = self.geom.mass * self.geom.gravity
        self.loaded = {}
        for c in (cp.name for cp in self.geom.contacts):
            col = f"lam_n_{c}"
            lam = df[col].to_numpy(dtype=float) if col in df else np.zeros(len(df))
            self.loaded[c] = lam > LOAD_FRACTION * weight

    def bounds(self, margin: float = 0.08):
        """(xmin, xmax, zmin, zmax) of every drawn point and of the ground below it, m."""
        xy = np.array([p for pts in self.points for p in pts.values()])
        x0, x1 = xy[:, 0].min() - margin, xy[:, 0].max() + margin
        ter = self.cfg.terrain
        if ter.is_stairs:
            # show both stair edges of the stance tread
            x0 = min(x0, ter.stair_w_back - 0.1)
            x1 = max(x1, ter.stair_w_front + 0.1)
        xs = np.linspace(x0, x1, 400)
        g = ground_height(ter, xs)
        z0 = min(g.min(), xy[:, 1].min()) - 0.06
        z1 = xy[:, 1].max() + 0.13 + margin / 2  # the head circle above the shoulder
        return x0, x1, z0, z1
