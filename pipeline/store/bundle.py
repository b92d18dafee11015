"""A run folder as one portable file, and back: to keep, share or resume a study elsewhere.

``python -m pipeline.store.bundle export RUN OUT`` writes every valid record of ``RUN`` and
the trajectories of its best solves (:func:`pipeline.store.best_solves`, or all with
``--trajectories all``) into one Parquet file; ``import OUT RUN`` writes them back as an
ordinary run folder, one file per record and trajectory. ``--stage-cache`` carries the
run's stage cache too (``pipeline.store.stage_cache``: ~1.5 MB per entry at full size), so
that a study resumed elsewhere serves the polishes it already computed. Records keep their
exact columns and types (each row carries its own schema); trajectories keep their exact
bytes, so their SHA-256 in the record still holds. A sweep resumed on the imported folder
skips the seeds it holds (same ``config_hash``) and solves the rest. Trajectories not
exported are absent after import (``has_trajectory`` then describes the original folder).

A full study's records are ~2 MB in a bundle (zstd; the repeated ``config_yaml`` text is
dictionary-encoded), against ~60 MB as separate files.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Dict, Iterable, Optional, Tuple

import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.store import atomic
from pipeline.store.best import best_solves
from pipeline.store.layout import record_path, trajectory_path
from pipeline.store.records import load_records, scan_tables
from pipeline.store.stage_cache import STAGE_CACHE

KIND, SCHEMA, PAYLOAD = "_bundle_kind", "_bundle_schema", "_bundle_bytes"
CACHE_PATH = "_bundle_path"  # a stage-cache file's path under run/stage_cache


def _stage_cache_rows(run: Path) -> pa.Table:
    root = run / STAGE_CACHE
    files = sorted(p for p in root.rglob("[!.]*") if p.is_file()) if root.is_dir() else []
    return pa.table({CACHE_PATH: pa.array([p.relative_to(root).as_posix() for p in files],
                                          pa.string()),
                     PAYLOAD: pa.array([p.read_bytes() for p in files], pa.binary()),
                     KIND: pa.array(["stage_cache"] * len(files), pa.string())})


def _import_stage_cache(table: pa.Table, run: Path) -> int:
    """Write the bundle's stage-cache files, every value before any key (a key always has
    its value, as in the cache itself); returns how many entries."""
    rows = [r for r, k in zip(table.select([CACHE_PATH, PAYLOAD]).to_pylist(),
                              table.column(KIND).to_pylist()) if k == "stage_cache"]
    for row in sorted(rows, key=lambda r: r[CACHE_PATH].endswith(".key.npy")):
        atomic.write_bytes(row[PAYLOAD], run / STAGE_CACHE / row[CACHE_PATH])
    return sum(r[CACHE_PATH].endswith(".key.npy") for r in rows)


def _trajectory_rows(run: Path, keys: Iterable[Tuple[str, int]]) -> pa.Table:
    rows = {"terrain": [], "seed": [], PAYLOAD: []}
    for terrain, seed in keys:
        path = trajectory_path(run, terrain, seed)
        if path.exists():
            rows["terrain"].append(terrain)
            rows["seed"].append(seed)
            rows[PAYLOAD].append(path.read_bytes())
    return pa.table({"terrain": pa.array(rows["terrain"], pa.string()),
                     "seed": pa.array(rows["seed"], pa.int64()),
                     PAYLOAD: pa.array(rows[PAYLOAD], pa.binary())})


def export_run(run: os.PathLike | str, out: os.PathLike | str,
               trajectories: str = "best", stage_cache: bool = False) -> Dict[str, int]:
    """Write the valid records of ``run`` and the chosen trajectories into ``out``.

    Parameters
    ----------
    run : path-like
        A run folder (``<paths.runs>/<sweep name>`` or a variant's sub-folder).
    out : path-like
        The bundle file (Parquet) to write, atomically.
    trajectories : {"best", "all", "none"}
        Which trajectories go with the records.
    stage_cache : bool
        Also the run's stage cache (every entry).

    Returns
    -------
    dict
        ``{"records": n, "trajectories": m}``, and ``"stage_cache": k`` entries if asked.
    """
    run = Path(run)
    valid, _ = scan_tables(run)
    if not valid:
        raise ValueError(f"{run}: no valid record to export")
    tables = []
    for (terrain, seed), (_, table) in sorted(valid.items()):
        schema = pa.array([table.schema.serialize().to_pybytes()], pa.binary())
        tables.append(table.append_column(SCHEMA, schema))
    records = pa.concat_tables(tables, promote_options="permissive")
    records = records.append_column(KIND, pa.array(["record"] * records.num_rows))
    if trajectories == "all":
        keys = sorted(valid)
    elif trajectories == "best":
        best = best_solves(load_records(run))
        keys = [(t, int(s)) for t, s in best["seed"].items()]
    else:
        keys = []
    traj = _trajectory_rows(run, keys)
    traj = traj.append_column(KIND, pa.array(["trajectory"] * traj.num_rows, pa.string()))
    parts = [records, traj] + ([_stage_cache_rows(run)] if stage_cache else [])
    bundle = pa.concat_tables(parts, promote_options="permissive")
    atomic.write_table(bundle, Path(out), compression="zstd")
    counts = {"records": records.num_rows, "trajectories": traj.num_rows}
    if stage_cache:
        counts["stage_cache"] = sum(p.as_py().endswith(".key.npy")
                                    for p in parts[-1].column(CACHE_PATH))
    return counts


def import_run(bundle: os.PathLike | str, run: os.PathLike | str,
               overwrite: bool = False) -> Dict[str, int]:
    """Write the records and trajectories of ``bundle`` into the run folder ``run``.

    A seed that already has a record in ``run`` is kept unless ``overwrite``; each file is
    written atomically, trajectory before record. Returns ``{"records": n,
    "trajectories": m, "kept": k}``, and ``"stage_cache": c`` entries if it carries any.
    """
    run = Path(run)
    table = pq.read_table(bundle)
    have, _ = scan_tables(run) if run.exists() else ({}, [])
    kinds = table.column(KIND).to_pylist()
    counts = {"records": 0, "trajectories": 0, "kept": 0}
    for i in (i for i, k in enumerate(kinds) if k == "trajectory"):
        row = table.slice(i, 1).to_pylist()[0]
        key = (row["terrain"], int(row["seed"]))
        if key in have and not overwrite:
            continue
        atomic.write_bytes(row[PAYLOAD], trajectory_path(run, *key))
        counts["trajectories"] += 1
    for i in (i for i, k in enumerate(kinds) if k == "record"):
        one = table.slice(i, 1)
        schema = pa.ipc.read_schema(pa.py_buffer(one.column(SCHEMA)[0].as_py()))
        key = (one.column("terrain")[0].as_py(), int(one.column("seed")[0].as_py()))
        if key in have and not overwrite:
            counts["kept"] += 1
            continue
        record = one.select(schema.names).cast(schema)
        atomic.write_table(record, record_path(run, *key))
        counts["records"] += 1
    if "stage_cache" in kinds:
        counts["stage_cache"] = _import_stage_cache(table, run)
    return counts


def main(argv: Optional[list] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pipeline.store.bundle", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("export", help="run folder -> bundle file")
    e.add_argument("run")
    e.add_argument("out")
    e.add_argument("--trajectories", choices=("best", "all", "none"), default="best")
    e.add_argument("--stage-cache", action="store_true", help="carry the stage cache too")
    i = sub.add_parser("import", help="bundle file -> run folder")
    i.add_argument("bundle")
    i.add_argument("run")
    i.add_argument("--overwrite", action="store_true")
    args = p.parse_args(argv)
    try:
        if args.command == "export":
            counts = export_run(args.run, args.out, args.trajectories, args.stage_cache)
            where = f"{args.run} -> {args.out} ({os.path.getsize(args.out) / 1e6:.1f} MB)"
        else:
            counts = import_run(args.bundle, args.run, args.overwrite)
            where = f"{args.bundle} -> {args.run}"
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{where}: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
