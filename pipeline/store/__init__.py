"""Crash-safe Parquet storage of solve results: one record and one trajectory per solve.

Layout of a run directory ``run_dir`` (``<paths.runs>/<sweep name>``), fixed so that any
result can be found from (terrain, seed) alone and re-running a sweep overwrites in place::

    run_dir/records/terrain=<terrain>/seed=<seed>.parquet       one row: the scalar record
    run_dir/trajectories/terrain=<terrain>/seed=<seed>.parquet  long table: one row per node

Every file is written atomically (a dot-named temporary file in the same directory,
``fsync``, then ``os.replace``), and the trajectory is written before the record. A
``kill -9`` at any moment therefore leaves either the old file, the new file or an
ignored dot-file; and a valid record implies that its trajectory is complete (the record
also holds the trajectory file's SHA-256, so a record never silently pairs with another
solve's trajectory).

The directories look Hive-partitioned but are never read as a partitioned dataset:
pyarrow would return ``terrain`` as a dictionary (pandas categorical) column. Each file
carries ``terrain`` and ``seed`` as ordinary columns and is read on its own.

Modules, by concern (this package re-exports their public names)::

    layout        run-folder layout, record_path / trajectory_path, terrain-name check
    atomic        temporary file + fsync + atomic rename, SHA-256, reading one file
    records       record schema, scan, quarantine, config_hashes, finished_seeds, load_records,
                  active_bounds (the decoded active-bound report)
    trajectories  trajectory_frame, trajectory_arrays, load_trajectories
    write         write_result (trajectory, then record) for any StorableResult
    best          verified_mask, best_solves: the one best-solve rule
    configs       node_counts, record_config (with the alias table of old config keys)
    validations   write_validation, load_validation, load_validation_series,
                  write_robustness, load_robustness
    bundle        export_run, import_run: a run folder as one Parquet file and back
    stage_cache   StageCache: the later stages' results of a run, shared by its workers

Importing the store imports neither CasADi nor the solver.
"""
from pipeline.store.best import best_solves, verified_mask
from pipeline.store.configs import (CONFIG_ALIASES, GUESS_ALIASES, node_counts, record_config,
                                    translate_aliases)
from pipeline.store.layout import (RECORDS, ROBUSTNESS, TRAJECTORIES, VALIDATION,
                                   VALIDATION_SERIES, record_path, trajectory_path)
from pipeline.store.records import (ACTIVE_BOUNDS, REQUIRED_RECORD_COLUMNS, SCHEMA_VERSION,
                                    STORE_COLUMNS, active_bounds, config_hashes, finished_seeds,
                                    load_records, quarantine, scan)
from pipeline.store.stage_cache import STAGE_CACHE, StageCache
from pipeline.store.trajectories import (ID_COLUMNS, load_trajectories, trajectory_arrays,
                                         trajectory_frame)
from pipeline.store.validations import (load_robustness, load_validation,
                                        load_validation_series, write_robustness,
                                        write_validation)
from pipeline.store.write import StorableResult, write_result

__all__ = [
    "SCHEMA_VERSION", "RECORDS", "TRAJECTORIES", "VALIDATION", "VALIDATION_SERIES", "ROBUSTNESS",
    "REQUIRED_RECORD_COLUMNS", "STORE_COLUMNS", "ID_COLUMNS", "GUESS_ALIASES",
    "CONFIG_ALIASES", "ACTIVE_BOUNDS", "StorableResult", "active_bounds",
    "record_path", "trajectory_path", "write_result", "trajectory_frame", "trajectory_arrays",
    "scan", "quarantine", "config_hashes", "finished_seeds", "load_records",
    "load_trajectories", "verified_mask", "best_solves", "node_counts", "record_config",
    "translate_aliases", "write_validation", "load_validation", "load_validation_series",
    "write_robustness", "load_robustness", "STAGE_CACHE", "StageCache",
]
