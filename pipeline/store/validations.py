"""Validation outcomes (``python -m pipeline.validate``), stored beside the run.

Files: ``<run>/validation/terrain=<t>/seed=<k>.parquet`` (one row) and
``<run>/validation_series/terrain=<t>/seed=<k>.parquet`` (the simulated time series),
written atomically, the series first with its SHA-256 in the record, as for solves; and
``<run>/robustness/terrain=<t>/seed=<k>.parquet``, one row per perturbed walk of the gait.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence, Tuple

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.store import atomic
from pipeline.store.layout import ROBUSTNESS, VALIDATION, VALIDATION_SERIES, solve_path
from pipeline.store.records import record_table


def write_validation(run_dir: os.PathLike | str, terrain: str, seed: int, row: Mapping[str, Any],
                     series: pd.DataFrame) -> Tuple[Path, Path]:
    """Store one validation: a one-row record and its simulated time series (atomic).

    Files: ``<run>/validation/terrain=<t>/seed=<k>.parquet`` and
    ``<run>/validation_series/terrain=<t>/seed=<k>.parquet``; the series is written
    first and its SHA-256 goes into the record, as for solves.
    """
    series_path = solve_path(run_dir, VALIDATION_SERIES, terrain, seed)
    digest = atomic.write_table(pa.Table.from_pandas(series, preserve_index=False), series_path)
    row = dict(row, terrain=terrain, seed=int(seed), series_sha256=digest)
    record_path_ = solve_path(run_dir, VALIDATION, terrain, seed)
    atomic.write_table(record_table(row), record_path_)
    return record_path_, series_path


def _load_all(run_dir: os.PathLike | str, kind: str) -> pd.DataFrame:
    """Every ``<run>/<kind>/terrain=*/seed=*.parquet`` concatenated (empty frame if none)."""
    root = Path(run_dir) / kind
    tables = [pq.read_table(p) for p in sorted(root.glob("terrain=*/seed=*.parquet"))]
    return atomic.to_frame(tables) if tables else pd.DataFrame()


def load_validation(run_dir: os.PathLike | str) -> pd.DataFrame:
    """All validation records of a run (empty frame if none)."""
    return _load_all(run_dir, VALIDATION)


def load_validation_series(run_dir: os.PathLike | str, terrain: str, seed: int) -> pd.DataFrame:
    """The simulated time series of one validation."""
    return pq.read_table(solve_path(run_dir, VALIDATION_SERIES, terrain, seed)).to_pandas()


def write_robustness(run_dir: os.PathLike | str, terrain: str, seed: int,
                     rows: Sequence[Mapping[str, Any]]) -> Path:
    """Store the perturbed walks of one gait (one row each, atomic, replacing earlier ones)."""
    frame = pd.DataFrame([dict(r, terrain=terrain, seed=int(seed)) for r in rows])
    path = solve_path(run_dir, ROBUSTNESS, terrain, seed)
    atomic.write_table(pa.Table.from_pandas(frame, preserve_index=False), path)
    return path


def load_robustness(run_dir: os.PathLike | str) -> pd.DataFrame:
    """All perturbed walks of a run (empty frame if none)."""
    return _load_all(run_dir, ROBUSTNESS)
