"""The scalar record of a solve: its schema, scanning a run for valid records, loading them.

A record is a one-row Parquet file (``records/terrain=<t>/seed=<k>.parquet``, see
:mod:`pipeline.store.layout`) of bool, int64, float64 and string columns. A record file is
*corrupt* if it cannot be read, does not have exactly one row, lacks a column of
:data:`REQUIRED_RECORD_COLUMNS` or its terrain/seed disagree with its path; corrupt files
are skipped with a warning and can be set aside with :func:`quarantine`.
"""
from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Set, Tuple

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.store.atomic import read_table, to_frame
from pipeline.store.layout import RECORDS, candidates

SCHEMA_VERSION = 1
REQUIRED_RECORD_COLUMNS = ("terrain", "seed", "status", "verified")
# Columns the store itself adds to a record; provenance must not overwrite them.
STORE_COLUMNS = ("sweep", "schema_version", "has_trajectory", "trajectory_sha256")
#: The active-bound report of a solve (:mod:`pipeline.active`): JSON text of a sorted list
#: of labels, null where the solve produced no solution or the record predates the column.
ACTIVE_BOUNDS = "active_bounds"


# --------------------------------------------------------------------------------------
# Schema
# --------------------------------------------------------------------------------------
def _scalar(key: str, value: Any) -> Tuple[Any, pa.DataType]:
    """A record value and its Arrow type (bool, int64, float64 or string)."""
    if isinstance(value, (bool, np.bool_)):  # before int: bool is an int subclass
        return bool(value), pa.bool_()
    if isinstance(value, (int, np.integer)):
        return int(value), pa.int64()
    if isinstance(value, (float, np.floating)):
        return float(value), pa.float64()
    if isinstance(value, str):
        return value, pa.string()
    if isinstance(value, os.PathLike):
        return os.fspath(value), pa.string()
    if value is None:
        return None, pa.string()  # a missing provenance item, e.g. no git commit
    if isinstance(value, (dict, list, tuple)):
        # e.g. IPOPT options: kept as text so the record stays one flat row
        return json.dumps(value, sort_keys=True, default=str), pa.string()
    raise TypeError(f"record column {key!r}: unsupported value of type {type(value).__name__}")


def record_table(row: Mapping[str, Any]) -> pa.Table:
    """The one-row Arrow table of a record (types of :func:`_scalar`; TypeError if unsupported)."""
    fields, arrays = [], []
    for key, value in row.items():
        v, typ = _scalar(key, value)
        fields.append(pa.field(key, typ))
        arrays.append(pa.array([v], type=typ))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


# --------------------------------------------------------------------------------------
# Scanning
# --------------------------------------------------------------------------------------
def _check_record(table: pa.Table, terrain: Optional[str], seed: Optional[int]) -> str:
    """Why a record table is invalid for its path ('' when valid)."""
    if terrain is None or seed is None:
        return "path is not terrain=<terrain>/seed=<int>.parquet"
    if table.num_rows != 1:
        return f"{table.num_rows} rows instead of 1"
    missing = [c for c in REQUIRED_RECORD_COLUMNS if c not in table.column_names]
    if missing:
        return f"missing columns {missing}"
    t = table.column("terrain")[0].as_py()
    s = table.column("seed")[0].as_py()
    if t != terrain or not isinstance(s, int) or isinstance(s, bool) or s != seed:
        return f"content (terrain={t!r}, seed={s!r}) disagrees with the path"
    return ""


def scan_tables(run_dir: Path, terrain: Optional[str] = None):
    """Read every record file of a run (of one terrain, if ``terrain`` is given).

    Returns
    -------
    valid : dict of (str, int) to (pathlib.Path, pyarrow.Table)
        (terrain, seed) -> the record's path and its one-row table.
    corrupt : list of (pathlib.Path, str)
        Corrupt record files and why.
    """
    valid: Dict[Tuple[str, int], Tuple[Path, pa.Table]] = {}
    corrupt: List[Tuple[Path, str]] = []
    for path, name, seed in candidates(run_dir / RECORDS, terrain):
        try:
            table = read_table(path)
        except Exception as exc:  # any unreadable file is corrupt, whatever the reason
            corrupt.append((path, f"unreadable ({type(exc).__name__}: {exc})"))
            continue
        why = _check_record(table, name, seed)
        if why:
            corrupt.append((path, why))
        else:
            valid[(name, seed)] = (path, table)
    return valid, corrupt


def scan(run_dir: os.PathLike | str, terrain: Optional[str] = None
         ) -> Tuple[Dict[Tuple[str, int], Path], List[Path]]:
    """Classify the record files of a run (of one terrain's folder, if ``terrain`` is
    given: a resume reads only the terrain it runs).

    A record file is corrupt if it cannot be read as Parquet, does not have exactly one
    row, lacks a column of ``terrain, seed, status, verified`` or its terrain/seed
    disagree with its path. Dot-files (temporaries) and ``*.corrupt`` files are ignored.

    Parameters
    ----------
    run_dir : path-like
        The run directory.
    terrain : str, optional
        Only ``records/terrain=<terrain>/``.

    Returns
    -------
    valid : dict of (str, int) to pathlib.Path
        (terrain, seed) -> record path.
    corrupt : list of pathlib.Path
        Corrupt record files (see :func:`quarantine`).
    """
    valid, corrupt = scan_tables(Path(run_dir), terrain)
    return {k: p for k, (p, _) in valid.items()}, [p for p, _ in corrupt]


def quarantine(paths: Iterable[os.PathLike | str]) -> List[Path]:
    """Rename corrupt files to ``<name>.corrupt`` so they are recomputed but kept.

    Parameters
    ----------
    paths : iterable of path-like
        Files to set aside, e.g. ``scan(run_dir)[1]``.

    Returns
    -------
    list of pathlib.Path
        The new names. An existing ``.corrupt`` file is never overwritten: the new one
        gets ``.corrupt.<n>``.
    """
    moved = []
    for p in map(Path, paths):
        target = p.with_name(p.name + ".corrupt")
        n = 1
        while target.exists():
            target = p.with_name(f"{p.name}.corrupt.{n}")
            n += 1
        os.replace(p, target)
        moved.append(target)
    return moved


def config_hashes(paths: Iterable[os.PathLike | str]) -> Set[str]:
    """The ``config_hash`` values of the given (valid) record files, reading that column only."""
    hashes: Set[str] = set()
    for path in paths:
        column = pq.read_table(path, columns=["config_hash"]).column("config_hash")
        hashes.update(v for v in column.to_pylist() if v is not None)
    return hashes


def finished_seeds(run_dir: os.PathLike | str, terrain: str) -> Set[int]:
    """Seeds of ``terrain`` with a valid record (whatever the solve's status).

    Parameters
    ----------
    run_dir : path-like
        The run directory.
    terrain : str
        Terrain name.

    Returns
    -------
    set of int
    """
    return {s for (_, s) in scan(run_dir, terrain)[0]}


def warn_corrupt(corrupt: Sequence[Tuple[Path, str]]) -> None:
    """Warn (``RuntimeWarning``, at the loader's caller) about skipped corrupt records."""
    if corrupt:
        listing = "; ".join(f"{p} ({why})" for p, why in corrupt)
        warnings.warn(f"skipping {len(corrupt)} corrupt record file(s): {listing}. "
                      "pipeline.store.quarantine() sets them aside so that they are "
                      "recomputed.", RuntimeWarning, stacklevel=3)


# --------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------
def load_records(run_dir: os.PathLike | str) -> pd.DataFrame:
    """All valid records of a run, one row per solve, sorted by (terrain, seed).

    Corrupt files are skipped with a ``RuntimeWarning`` naming them.

    Parameters
    ----------
    run_dir : path-like
        The run directory.

    Returns
    -------
    pandas.DataFrame
        String columns as pandas ``str`` (never categorical), ``seed`` int64, booleans
        bool, floats float64 (units as in :class:`pipeline.solve.SolveResult`);
        ``active_bounds`` is JSON text (decoded by :func:`active_bounds`), None for
        records that lack it. Empty with columns ``terrain, seed, status, verified`` when
        there is no record.
    """
    valid, corrupt = scan_tables(Path(run_dir))
    warn_corrupt(corrupt)
    if not valid:
        return pd.DataFrame({"terrain": pd.Series([], dtype=str),
                             "seed": pd.Series([], dtype=np.int64),
                             "status": pd.Series([], dtype=str),
                             "verified": pd.Series([], dtype=bool)})
    df = to_frame([valid[k][1] for k in sorted(valid)])
    if ACTIVE_BOUNDS not in df:  # records written before the active-bound report
        df[ACTIVE_BOUNDS] = pd.Series([None] * len(df), dtype=object, index=df.index)
    return df.sort_values(["terrain", "seed"], kind="stable").reset_index(drop=True)


def active_bounds(records: pd.DataFrame) -> pd.Series:
    """The ``active_bounds`` column decoded: a tuple of labels per record, None where unknown.

    Parameters
    ----------
    records : pandas.DataFrame
        ``load_records`` output (a frame without the column gives None everywhere).

    Returns
    -------
    pandas.Series
        Object series on ``records.index``: a sorted tuple of active-bound labels
        (:mod:`pipeline.active`; ``()`` when none is active), or None for a record without a
        solution or from before the report.
    """
    column = records[ACTIVE_BOUNDS] if ACTIVE_BOUNDS in records else \
        pd.Series([None] * len(records), index=records.index, dtype=object)

    def decode(value):
        if not isinstance(value, str) or not value:
            return None
        return tuple(sorted(json.loads(value)))

    return column.map(decode).astype(object)
