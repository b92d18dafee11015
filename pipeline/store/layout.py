"""Where a run's files live: the run-folder layout, file paths and name checks.

A run directory ``run_dir`` (``<paths.runs>/<sweep name>``) is laid out so that any result
can be found from (terrain, seed) alone and re-running a sweep overwrites in place::

    run_dir/records/terrain=<terrain>/seed=<seed>.parquet            one row: the scalar record
    run_dir/trajectories/terrain=<terrain>/seed=<seed>.parquet       long table: one row per node
    run_dir/validation/terrain=<terrain>/seed=<seed>.parquet         one row per validation
    run_dir/validation_series/terrain=<terrain>/seed=<seed>.parquet  its simulated time series
    run_dir/robustness/terrain=<terrain>/seed=<seed>.parquet         one row per perturbed walk

The directories look Hive-partitioned but are never read as a partitioned dataset (see
:func:`pipeline.store.atomic.read_table`).
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Iterable, Optional, Tuple

RECORDS = "records"
TRAJECTORIES = "trajectories"
VALIDATION = "validation"
VALIDATION_SERIES = "validation_series"
ROBUSTNESS = "robustness"

_SEED_FILE = re.compile(r"^seed=(-?\d+)\.parquet$")
_TERRAIN_DIR = re.compile(r"^terrain=(.+)$")


def check_name(terrain: str) -> str:
    """``terrain`` as a string, if it can be a directory name (else ``ValueError``)."""
    # The terrain is a directory name: a separator would silently nest directories and
    # scan() could no longer map a path back to (terrain, seed).
    terrain = str(terrain)
    if not terrain or terrain.startswith(".") or any(ch in terrain for ch in "/\\\0"):
        raise ValueError(f"terrain name {terrain!r} cannot be used as a directory name")
    return terrain


def solve_path(run_dir: os.PathLike | str, kind: str, terrain: str, seed: int) -> Path:
    """``run_dir/<kind>/terrain=<terrain>/seed=<seed>.parquet`` (``kind``: a folder above)."""
    return terrain_dir(Path(run_dir) / kind, terrain) / f"seed={int(seed)}.parquet"


def terrain_dir(root: Path, terrain: str) -> Path:
    """``root/terrain=<terrain>``: one terrain's folder of a kind (``root``: ``run_dir/<kind>``)."""
    return root / f"terrain={check_name(terrain)}"


def record_path(run_dir: os.PathLike | str, terrain: str, seed: int) -> Path:
    """Path of the one-row scalar record of a solve.

    Parameters
    ----------
    run_dir : path-like
        The run directory, ``<paths.runs>/<sweep name>``.
    terrain : str
        Terrain name (``cfg.terrain.name``).
    seed : int
        Replicate index.

    Returns
    -------
    pathlib.Path
        ``run_dir/records/terrain=<terrain>/seed=<seed>.parquet``.
    """
    return solve_path(run_dir, RECORDS, terrain, seed)


def trajectory_path(run_dir: os.PathLike | str, terrain: str, seed: int) -> Path:
    """Path of the long trajectory table of a solve.

    Parameters
    ----------
    run_dir : path-like
        The run directory, ``<paths.runs>/<sweep name>``.
    terrain : str
        Terrain name.
    seed : int
        Replicate index.

    Returns
    -------
    pathlib.Path
        ``run_dir/trajectories/terrain=<terrain>/seed=<seed>.parquet``.
    """
    return solve_path(run_dir, TRAJECTORIES, terrain, seed)


def candidates(root: Path, terrain: Optional[str] = None
               ) -> Iterable[Tuple[Path, Optional[str], Optional[int]]]:
    """Every non-dot ``*.parquet`` file two levels under ``root`` with its parsed key (only
    under ``terrain=<terrain>`` if ``terrain`` is given).

    Yields (path, terrain, seed) in sorted order; terrain or seed is None when the
    directory or file name does not follow the layout.
    """
    if not root.is_dir():
        return
    tdirs = sorted(root.iterdir()) if terrain is None else [terrain_dir(root, terrain)]
    for tdir in tdirs:
        if tdir.name.startswith(".") or not tdir.is_dir():
            continue
        tm = _TERRAIN_DIR.match(tdir.name)
        for f in sorted(tdir.iterdir()):
            # dot-files are temporaries of an interrupted write; *.corrupt are quarantined
            if f.name.startswith(".") or not f.name.endswith(".parquet") or not f.is_file():
                continue
            sm = _SEED_FILE.match(f.name)
            yield f, (tm.group(1) if tm else None), (int(sm.group(1)) if sm else None)
