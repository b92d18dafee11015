"""Storing one solve: its trajectory, then its scalar record, each atomically.

The trajectory is written before the record, so a valid record implies that its
trajectory is complete; the record also holds the trajectory file's SHA-256, so a record
never silently pairs with another solve's trajectory. The solve is any object with the
attributes of :class:`StorableResult` (:class:`pipeline.solve.SolveResult` is one): the
store does not import the solver. Every file goes through
:func:`pipeline.store.atomic.write_table`, looked up at call time, so a test can replace
that one function (e.g. to simulate a full disk).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Protocol

import numpy as np
import pyarrow as pa

from pipeline.config import Config
from pipeline.store import atomic
from pipeline.store.layout import record_path, trajectory_path
from pipeline.store.records import SCHEMA_VERSION, STORE_COLUMNS, record_table
from pipeline.store.trajectories import trajectory_frame


class StorableResult(Protocol):
    """What :func:`write_result` needs of a solve (e.g. :class:`pipeline.solve.SolveResult`)."""

    terrain: str  # terrain name, = cfg.terrain.name
    seed: int  # replicate index
    # arrays of trajectory_frame, or None when the solve produced no solution
    trajectory: Optional[Mapping[str, np.ndarray]]

    def record(self) -> Mapping[str, Any]:
        """The record's scalar columns (str, bool, int, float or None values)."""
        ...


def write_result(run_dir: os.PathLike | str, result: StorableResult,
                 provenance: Mapping[str, Any], cfg: Config) -> Path:
    """Store one solve: its trajectory (if any), then its scalar record, each atomically.

    Parameters
    ----------
    run_dir : path-like
        The run directory; its name is stored as the ``sweep`` column.
    result : StorableResult
        The solve (a :class:`pipeline.solve.SolveResult`). ``result.record()`` gives the
        record's scalar columns.
    provenance : mapping
        Extra record columns (config_hash, config_yaml, git_commit, versions, hostname,
        started_at, finished_at, ipopt_options, ...): str, bool, int or float values;
        dicts and lists are stored as JSON text, ``None`` as a null string.
    cfg : Config
        The configuration of the solve (names of coordinates, joints, contacts and
        domains for the trajectory table).

    Returns
    -------
    pathlib.Path
        The record's path.

    Raises
    ------
    ValueError
        If ``cfg`` does not describe ``result`` (terrain, array shapes) or provenance
        reuses a record column name. Nothing is written in that case.
    """
    run_dir = Path(run_dir)
    if cfg.terrain.name != result.terrain:
        raise ValueError(f"cfg.terrain.name={cfg.terrain.name!r} but the result is for "
                         f"terrain {result.terrain!r}")
    rec_path = record_path(run_dir, result.terrain, result.seed)
    traj_path = trajectory_path(run_dir, result.terrain, result.seed)
    row: Dict[str, Any] = dict(result.record())
    clash = sorted(set(provenance) & (set(row) | set(STORE_COLUMNS)))
    if clash:
        raise ValueError(f"provenance keys {clash} would overwrite record columns")
    row.update(provenance)
    row["sweep"] = run_dir.name
    row["schema_version"] = SCHEMA_VERSION
    row["has_trajectory"] = result.trajectory is not None
    # build both tables before writing anything: a bad input must not leave a half result
    record_table({**row, "trajectory_sha256": ""})  # raises TypeError on a bad value
    traj_table = None
    if result.trajectory is not None:
        traj_table = pa.Table.from_pandas(
            trajectory_frame(result.trajectory, cfg, result.terrain, result.seed),
            preserve_index=False)
    if traj_table is not None:
        # trajectory first: a record on disk then always has its complete trajectory
        row["trajectory_sha256"] = atomic.write_table(traj_table, traj_path)
    else:
        row["trajectory_sha256"] = ""
    atomic.write_table(record_table(row), rec_path)
    if traj_table is None and traj_path.exists():
        # a stale trajectory of an earlier solve of this (terrain, seed); the new record
        # already says has_trajectory=False, so removing it now is safe at any moment
        traj_path.unlink()
    return rec_path
