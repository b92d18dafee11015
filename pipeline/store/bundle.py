"""A run folder as one portable file, and back: to keep, share or resume a study elsewhere.

``python -m pipeline.store.bundle export RUN OUT`` writes every valid record of ``RUN`` and
the trajectories of its best solves (:func:`pipeline.store.best_solves`, or all with
``--trajectories all``) into one Parquet file; ``import OUT RUN`` writes them back as an
ordinary run folder, one file per record and trajectory. Records keep their exact columns
and types (each row carries its own schema); trajectories keep their exact bytes, so their
SHA-256 in the record still holds. A sweep resumed on the imported folder skips the seeds
it holds (same ``config_hash``) and solves the rest. Trajectories not exported are absent
after import (``has_trajectory`` then describes the original folder).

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

KIND, SCHEMA, PAYLOAD = "_bundle_kind", "_bundle_schema", "_bundle_bytes"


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
               trajectories: str = "best") -> Dict[str, int]:
    """Write the valid records of ``run`` and the chosen trajectories into ``out``.

    Parameters
    ----------
    run : path-like
        A run folder (``<paths.runs>/<sweep name>`` or a variant's sub-folder).
    out : path-like
        The bundle file (Parquet) to write, atomically.
    trajectories : {"best", "all", "none"}
        Which trajectories go with the records.

    Returns
    -------
    dict
        ``{"records": n, "trajectories": m}``.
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
    bundle = pa.concat_tables([records, traj], promote_options="permissive")
    atomic.write_table(bundle, Path(out), compression="zstd")
    return {"records": records.num_rows, "trajectories": traj.num_rows}


def import_run(bundle: os.PathLike | str, run: os.PathLike | str,
               overwrite: bool = False) -> Dict[str, int]:
    """Write the records and trajectories of ``bundle`` into the run folder ``run``.

    A seed that already has a record in ``run`` is kept unless ``overwrite``; each file is
    written atomically, trajectory before record. Returns ``{"records": n,
    "trajectories": m, "kept": k}``.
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
    return counts


def main(argv: Optional[list] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pipeline.store.bundle", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("export", help="run folder -> bundle file")
    e.add_argument("run")
    e.add_argument("out")
    e.add_argument("--trajectories", choices=("best", "all", "none"), default="best")
    i = sub.add_parser("import", help="bundle file -> run folder")
    i.add_argument("bundle")
    i.add_argument("run")
    i.add_argument("--overwrite", action="store_true")
    args = p.parse_args(argv)
    try:
        if args.command == "export":
            counts = export_run(args.run, args.out, args.trajectories)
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
