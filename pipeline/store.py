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
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import uuid
import warnings
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Set, Tuple

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from pipeline.config import Config, ConfigError
from pipeline.compose import compose, to_object
from pipeline.robot import build_geometry
from pipeline.schedule import ContactSchedule
from pipeline.solve import SolveResult

SCHEMA_VERSION = 1
RECORDS = "records"
TRAJECTORIES = "trajectories"
REQUIRED_RECORD_COLUMNS = ("terrain", "seed", "status", "verified")
# Columns the store itself adds to a record; provenance must not overwrite them.
STORE_COLUMNS = ("sweep", "schema_version", "has_trajectory", "trajectory_sha256")
ID_COLUMNS = ("terrain", "seed", "domain", "domain_name", "node", "time")

_SEED_FILE = re.compile(r"^seed=(-?\d+)\.parquet$")
_TERRAIN_DIR = re.compile(r"^terrain=(.+)$")
# Per-contact column groups of the long table, in column order.
_CONTACT_GROUPS = ("lam_n", "lam_t", "lam_tm", "lam_tp", "gam_t", "gam_n")
_CONTACT_BLOCKS = ("lam_n", "lam_tm", "lam_tp", "gam_t", "gam_n")  # lam_t is derived


# --------------------------------------------------------------------------------------
# Layout
# --------------------------------------------------------------------------------------
def _check_name(terrain: str) -> str:
    # The terrain is a directory name: a separator would silently nest directories and
    # scan() could no longer map a path back to (terrain, seed).
    terrain = str(terrain)
    if not terrain or terrain.startswith(".") or any(ch in terrain for ch in "/\\\0"):
        raise ValueError(f"terrain name {terrain!r} cannot be used as a directory name")
    return terrain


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
    return Path(run_dir) / RECORDS / f"terrain={_check_name(terrain)}" / f"seed={int(seed)}.parquet"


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
    return (Path(run_dir) / TRAJECTORIES / f"terrain={_check_name(terrain)}"
            / f"seed={int(seed)}.parquet")


# --------------------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------------------
def _fsync_dir(directory: Path) -> None:
    # Makes the rename itself durable (a power cut after os.replace could otherwise
    # lose the directory entry). Not supported on every platform: best effort.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _atomic_write_table(table: pa.Table, path: Path) -> str:
    """Write ``table`` to ``path`` atomically; return the file's SHA-256 (hex).

    The temporary file is a dot-file in the destination directory: the loader ignores
    dot-files, and ``os.replace`` is atomic only within one file system.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    # pid for humans inspecting leftovers, a random token so threads never collide
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "wb") as fh:
            pq.write_table(table, fh)
            fh.flush()
            os.fsync(fh.fileno())
        digest = _sha256(tmp)
        os.replace(tmp, path)
    except BaseException:
        # an exception (not a kill) must not leave the temporary file behind
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    _fsync_dir(path.parent)
    return digest


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# --------------------------------------------------------------------------------------
# Records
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


def _record_table(row: Mapping[str, Any]) -> pa.Table:
    fields, arrays = [], []
    for key, value in row.items():
        v, typ = _scalar(key, value)
        fields.append(pa.field(key, typ))
        arrays.append(pa.array([v], type=typ))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


def write_result(run_dir: os.PathLike | str, result: SolveResult, provenance: Mapping[str, Any],
                 cfg: Config) -> Path:
    """Store one solve: its trajectory (if any), then its scalar record, each atomically.

    Parameters
    ----------
    run_dir : path-like
        The run directory; its name is stored as the ``sweep`` column.
    result : SolveResult
        The solve. ``result.record()`` gives the record's scalar columns.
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
    _record_table({**row, "trajectory_sha256": ""})  # raises TypeError on a bad value
    traj_table = None
    if result.trajectory is not None:
        traj_table = pa.Table.from_pandas(
            trajectory_frame(result.trajectory, cfg, result.terrain, result.seed),
            preserve_index=False)
    if traj_table is not None:
        # trajectory first: a record on disk then always has its complete trajectory
        row["trajectory_sha256"] = _atomic_write_table(traj_table, traj_path)
    else:
        row["trajectory_sha256"] = ""
    _atomic_write_table(_record_table(row), rec_path)
    if traj_table is None and traj_path.exists():
        # a stale trajectory of an earlier solve of this (terrain, seed); the new record
        # already says has_trajectory=False, so removing it now is safe at any moment
        traj_path.unlink()
    return rec_path


# --------------------------------------------------------------------------------------
# Trajectories (long format)
# --------------------------------------------------------------------------------------
def trajectory_frame(traj: Mapping[str, np.ndarray], cfg: Config, terrain: str,
                     seed: int) -> pd.DataFrame:
    """The long table of one trajectory: one row per node, one column per component.

    Parameters
    ----------
    traj : mapping of str to numpy.ndarray
        ``SolveResult.trajectory``: node blocks ``q, dq, ddq`` [nodes x 9] (m, rad, and
        their first/second time derivatives), ``u`` [nodes x 6] (N m), contact blocks
        ``lam_n, lam_tm, lam_tp, gam_t, gam_n`` [nodes x 4] (N), ``pow_pos, pow_neg``
        [nodes x 6] (W), impulses ``imp_t, imp_n`` [4 x domains] (N s), ``dt``
        [1 x domains] (s), ``step`` [1 x 1] (m), node times ``t`` (s), ``domain`` and
        ``node`` (indices).
    cfg : Config
        Gives coordinate, joint, contact and domain names.
    terrain : str
        Stored in the ``terrain`` column.
    seed : int
        Stored in the ``seed`` column.

    Returns
    -------
    pandas.DataFrame
        Columns ``terrain, seed, domain, domain_name, node, time`` (s), then
        ``q_<coord>, dq_<coord>, ddq_<coord>``, ``u_<joint>``, per contact
        ``lam_n_<c>, lam_t_<c>`` (= lam_tp - lam_tm), ``lam_tm_<c>, lam_tp_<c>,
        gam_t_<c>, gam_n_<c>``, ``pow_pos_<joint>, pow_neg_<joint>``, ``imp_t_<c>,
        imp_n_<c>`` (impulse into the domain at its node 0, NaN elsewhere), ``dt`` (the
        domain's interval, s) and ``step_length`` (m).
    """
    geom = build_geometry(cfg.robot)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    coords = list(geom.coord_names)
    joints = [coords[i] for i in geom.actuated]
    contacts = list(sched.contacts)
    names = [d.name for d in sched.domains]
    n_nodes = int(sum(sched.node_counts))
    n_dom = len(names)
    expected = {"q": (n_nodes, len(coords)), "dq": (n_nodes, len(coords)),
                "ddq": (n_nodes, len(coords)), "u": (n_nodes, len(joints)),
                "pow_pos": (n_nodes, len(joints)), "pow_neg": (n_nodes, len(joints)),
                "imp_t": (len(contacts), n_dom), "imp_n": (len(contacts), n_dom),
                "dt": (1, n_dom), "step": (1, 1), "t": (n_nodes,), "domain": (n_nodes,),
                "node": (n_nodes,)}
    expected.update({k: (n_nodes, len(contacts)) for k in _CONTACT_BLOCKS})
    for key, shape in expected.items():
        if key not in traj:
            raise ValueError(f"trajectory lacks {key!r}")
        if np.shape(traj[key]) != shape:
            raise ValueError(f"trajectory[{key!r}] has shape {np.shape(traj[key])}, "
                             f"the configuration implies {shape}")
    domain = np.asarray(traj["domain"]).astype(np.int32)
    node = np.asarray(traj["node"]).astype(np.int32)
    first = node == 0
    cols: Dict[str, Any] = {
        "terrain": pd.Series([str(terrain)] * n_nodes, dtype=str),
        "seed": np.full(n_nodes, int(seed), dtype=np.int64),
        "domain": domain,
        "domain_name": pd.Series([names[d] for d in domain], dtype=str),
        "node": node,
        "time": np.asarray(traj["t"], dtype=np.float64),
    }

    def f64(a):
        return np.asarray(a, dtype=np.float64)

    for block in ("q", "dq", "ddq"):
        for j, c in enumerate(coords):
            cols[f"{block}_{c}"] = f64(traj[block][:, j])
    for j, c in enumerate(joints):
        cols[f"u_{c}"] = f64(traj["u"][:, j])
    lam_t = f64(traj["lam_tp"]) - f64(traj["lam_tm"])
    for group in _CONTACT_GROUPS:
        values = lam_t if group == "lam_t" else f64(traj[group])
        for i, c in enumerate(contacts):
            cols[f"{group}_{c}"] = values[:, i]
    for block in ("pow_pos", "pow_neg"):
        for j, c in enumerate(joints):
            cols[f"{block}_{c}"] = f64(traj[block][:, j])
    for block in ("imp_t", "imp_n"):
        imp = f64(traj[block])
        for i, c in enumerate(contacts):
            col = np.full(n_nodes, np.nan)
            # the impulse into domain n acts at its first node (eq. 7)
            col[first] = imp[i, domain[first]]
            cols[f"{block}_{c}"] = col
    cols["dt"] = f64(traj["dt"]).ravel()[domain]
    cols["step_length"] = np.full(n_nodes, float(np.asarray(traj["step"]).ravel()[0]))
    return pd.DataFrame(cols)


def _prefixed(df: pd.DataFrame, prefix: str) -> List[str]:
    # column order is the write order, i.e. coordinate / joint / schedule contact order
    return [c for c in df.columns if c.startswith(prefix)]


def trajectory_arrays(df: pd.DataFrame) -> Dict[str, np.ndarray]:
    """Convert one solve's long table back to the trajectory dict of :func:`solve`.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows of exactly one (terrain, seed), e.g. from :func:`load_trajectories`.

    Returns
    -------
    dict of str to numpy.ndarray
        The arrays of ``SolveResult.trajectory`` with their shapes (node blocks
        [nodes x n], ``imp_t, imp_n`` [contacts x domains], ``dt`` [1 x domains],
        ``step`` [1 x 1], ``t``, ``domain``, ``node`` [nodes]); float values are exact.
        ``verify_trajectory(cfg, trajectory_arrays(df))`` re-verifies stored data.

    Raises
    ------
    ValueError
        If ``df`` is empty or holds more than one solve.
    """
    if df.empty:
        raise ValueError("empty trajectory table")
    keys = df[["terrain", "seed"]].drop_duplicates()
    if len(keys) != 1:
        raise ValueError(f"trajectory table holds {len(keys)} solves; select one (terrain, seed)")
    df = df.sort_values(["domain", "node"], kind="stable")
    out: Dict[str, np.ndarray] = {}
    for block in ("q", "dq", "ddq", "u", *_CONTACT_BLOCKS, "pow_pos", "pow_neg"):
        out[block] = df[_prefixed(df, f"{block}_")].to_numpy(dtype=np.float64, copy=True)
    domain = df["domain"].to_numpy(dtype=np.int64)
    first = (df["node"] == 0).to_numpy()
    n_dom = int(domain.max()) + 1
    order = np.argsort(domain[first], kind="stable")
    for block in ("imp_t", "imp_n"):
        # rows = contacts, columns = domains, in domain order
        out[block] = df.loc[first, _prefixed(df, f"{block}_")].to_numpy(
            dtype=np.float64)[order].T.copy()
    out["dt"] = df.loc[first, "dt"].to_numpy(dtype=np.float64)[order].reshape(1, n_dom)
    out["step"] = np.array([[df["step_length"].iloc[0]]], dtype=np.float64)
    out["t"] = df["time"].to_numpy(dtype=np.float64, copy=True)
    out["domain"] = domain
    out["node"] = df["node"].to_numpy(dtype=np.int64)
    return out


# --------------------------------------------------------------------------------------
# Scanning and loading
# --------------------------------------------------------------------------------------
def _candidates(root: Path) -> Iterable[Tuple[Path, Optional[str], Optional[int]]]:
    """Every non-dot ``*.parquet`` file two levels under ``root`` with its parsed key."""
    if not root.is_dir():
        return
    for tdir in sorted(root.iterdir()):
        if tdir.name.startswith(".") or not tdir.is_dir():
            continue
        tm = _TERRAIN_DIR.match(tdir.name)
        for f in sorted(tdir.iterdir()):
            # dot-files are temporaries of an interrupted write; *.corrupt are quarantined
            if f.name.startswith(".") or not f.name.endswith(".parquet") or not f.is_file():
                continue
            sm = _SEED_FILE.match(f.name)
            yield f, (tm.group(1) if tm else None), (int(sm.group(1)) if sm else None)


def _read(path: Path) -> pa.Table:
    # ParquetFile reads exactly this file: no Hive partition columns are inferred
    with pq.ParquetFile(path) as pf:
        return pf.read()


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


def _scan_tables(run_dir: Path):
    valid: Dict[Tuple[str, int], Tuple[Path, pa.Table]] = {}
    corrupt: List[Tuple[Path, str]] = []
    for path, terrain, seed in _candidates(run_dir / RECORDS):
        try:
            table = _read(path)
        except Exception as exc:  # any unreadable file is corrupt, whatever the reason
            corrupt.append((path, f"unreadable ({type(exc).__name__}: {exc})"))
            continue
        why = _check_record(table, terrain, seed)
        if why:
            corrupt.append((path, why))
        else:
            valid[(terrain, seed)] = (path, table)
    return valid, corrupt


def scan(run_dir: os.PathLike | str) -> Tuple[Dict[Tuple[str, int], Path], List[Path]]:
    """Classify the record files of a run.

    A record file is corrupt if it cannot be read as Parquet, does not have exactly one
    row, lacks a column of ``terrain, seed, status, verified`` or its terrain/seed
    disagree with its path. Dot-files (temporaries) and ``*.corrupt`` files are ignored.

    Parameters
    ----------
    run_dir : path-like
        The run directory.

    Returns
    -------
    valid : dict of (str, int) to pathlib.Path
        (terrain, seed) -> record path.
    corrupt : list of pathlib.Path
        Corrupt record files (see :func:`quarantine`).
    """
    valid, corrupt = _scan_tables(Path(run_dir))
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
    valid, _ = scan(run_dir)
    return {s for (t, s) in valid if t == terrain}


def _warn_corrupt(corrupt: Sequence[Tuple[Path, str]]) -> None:
    if corrupt:
        listing = "; ".join(f"{p} ({why})" for p, why in corrupt)
        warnings.warn(f"skipping {len(corrupt)} corrupt record file(s): {listing}. "
                      "pipeline.store.quarantine() sets them aside so that they are "
                      "recomputed.", RuntimeWarning, stacklevel=3)


def _to_frame(tables: List[pa.Table]) -> pd.DataFrame:
    # permissive: records of failed solves lack e.g. dt_* columns -> null (NaN) there;
    # an int column with such gaps becomes float64, as in any pandas concat
    table = pa.concat_tables(tables, promote_options="permissive")
    return table.to_pandas()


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
        bool, floats float64 (units as in :class:`pipeline.solve.SolveResult`). Empty
        with columns ``terrain, seed, status, verified`` when there is no record.
    """
    valid, corrupt = _scan_tables(Path(run_dir))
    _warn_corrupt(corrupt)
    if not valid:
        return pd.DataFrame({"terrain": pd.Series([], dtype=str),
                             "seed": pd.Series([], dtype=np.int64),
                             "status": pd.Series([], dtype=str),
                             "verified": pd.Series([], dtype=bool)})
    df = _to_frame([valid[k][1] for k in sorted(valid)])
    return df.sort_values(["terrain", "seed"], kind="stable").reset_index(drop=True)


def load_trajectories(run_dir: os.PathLike | str, terrain: Optional[str] = None,
                      seeds: Optional[Iterable[int]] = None) -> pd.DataFrame:
    """Long trajectory tables of the chosen solves (see :func:`trajectory_frame`).

    Only solves with a valid record whose trajectory file matches the record's SHA-256
    are returned, so an orphan trajectory (a write interrupted before its record) or a
    damaged one is never mistaken for a result; damaged ones are skipped with a
    ``RuntimeWarning``.

    Parameters
    ----------
    run_dir : path-like
        The run directory.
    terrain : str, optional
        Only this terrain (all when None).
    seeds : iterable of int, optional
        Only these seeds (all when None).

    Returns
    -------
    pandas.DataFrame
        Sorted by (terrain, seed) and node order; ``terrain``, ``domain_name`` str,
        ``seed`` int64, ``domain``, ``node`` int32, the rest float64. Empty with columns
        ``terrain, seed, domain, domain_name, node, time`` when nothing matches.
    """
    valid, corrupt = _scan_tables(Path(run_dir))
    _warn_corrupt(corrupt)
    wanted = None if seeds is None else {int(s) for s in seeds}
    tables, bad = [], []
    for key in sorted(valid):
        t, s = key
        if (terrain is not None and t != terrain) or (wanted is not None and s not in wanted):
            continue
        rec = valid[key][1]
        if "has_trajectory" not in rec.column_names or not rec.column("has_trajectory")[0].as_py():
            continue
        path = trajectory_path(run_dir, t, s)
        sha = (rec.column("trajectory_sha256")[0].as_py()
               if "trajectory_sha256" in rec.column_names else None)
        try:
            if sha and _sha256(path) != sha:
                bad.append((path, "does not match its record's SHA-256"))
                continue
            tables.append(_read(path))
        except Exception as exc:
            bad.append((path, f"unreadable ({type(exc).__name__}: {exc})"))
    if bad:
        warnings.warn("skipping trajectory file(s): "
                      + "; ".join(f"{p} ({why})" for p, why in bad), RuntimeWarning,
                      stacklevel=2)
    if not tables:
        return pd.DataFrame({"terrain": pd.Series([], dtype=str),
                             "seed": pd.Series([], dtype=np.int64),
                             "domain": pd.Series([], dtype=np.int32),
                             "domain_name": pd.Series([], dtype=str),
                             "node": pd.Series([], dtype=np.int32),
                             "time": pd.Series([], dtype=np.float64)})
    return _to_frame(tables).reset_index(drop=True)


# --------------------------------------------------------------------------------------
# The best verified solve per terrain
# --------------------------------------------------------------------------------------
def verified_mask(records: pd.DataFrame) -> pd.Series:
    """Boolean mask of verified solves with a finite COT (missing flags count as False)."""
    verified = records["verified"].fillna(False).astype(bool)
    cot = pd.to_numeric(records["cot"], errors="coerce") if "cot" in records else np.nan
    return verified & np.isfinite(cot)


def best_solves(records: pd.DataFrame) -> pd.DataFrame:
    """The verified solve of lowest COT per terrain (ties: lowest seed).

    Parameters
    ----------
    records : pandas.DataFrame
        ``pipeline.store.load_records`` output (one row per solve).

    Returns
    -------
    pandas.DataFrame
        One row per terrain that has at least one verified solve, indexed by terrain, with
        all record columns. Terrains without a verified solve are absent.
    """
    if records.empty or "cot" not in records:
        return records.iloc[0:0].set_index("terrain")
    ok = records[verified_mask(records)]
    ok = ok.sort_values(["terrain", "cot", "seed"], kind="stable")
    return ok.drop_duplicates("terrain", keep="first").set_index("terrain")


# --------------------------------------------------------------------------------------
# A stored solve's configuration
# --------------------------------------------------------------------------------------
def node_counts(record: pd.Series) -> Optional[List[int]]:
    """The node counts per domain stored in a record's ``n_nodes`` (JSON text), or None."""
    raw = record.get("n_nodes") if hasattr(record, "get") else None
    if raw is None or (isinstance(raw, float) and np.isnan(raw)):
        return None
    if isinstance(raw, str):
        return [int(v) for v in json.loads(raw)]
    return [int(v) for v in raw]


def record_config(record: pd.Series) -> Config:
    """Rebuild the configuration of a stored solve.

    The record's ``config_yaml`` (the resolved configuration of the solve) is used when
    present, so that a sweep run with another robot or schedule is drawn with its own
    geometry; otherwise ``conf/`` is composed from the record's terrain, node counts and
    formulation.

    Parameters
    ----------
    record : pandas.Series
        One row of ``load_records``.

    Returns
    -------
    pipeline.config.Config
    """
    text = record.get("config_yaml")
    if isinstance(text, str) and text.strip():
        try:
            merged = OmegaConf.merge(OmegaConf.structured(Config), OmegaConf.create(text))
            return to_object(merged)
        except (ConfigError, OmegaConfBaseException, ValueError, TypeError) as exc:
            # an older or foreign schema: fall back to conf/
            warnings.warn(f"stored config_yaml of {record.get('terrain')!r} seed "
                          f"{record.get('seed')!r} does not load ({exc}); composing conf/ "
                          "from its terrain and node counts instead", RuntimeWarning,
                          stacklevel=2)
    overrides = [f"terrain={record['terrain']}"]
    nodes = node_counts(record)
    if nodes:
        overrides.append("nodes=[" + ",".join(str(n) for n in nodes) + "]")
    form = record.get("formulation")
    if isinstance(form, str) and form:
        overrides.append(f"formulation={form}")
    return compose(overrides)


# --------------------------------------------------------------------------------------
# Validation outcomes (python -m pipeline.validate), beside the run
# --------------------------------------------------------------------------------------
VALIDATION = "validation"
VALIDATION_SERIES = "validation_series"


def write_validation(run_dir: os.PathLike | str, terrain: str, seed: int, row: Mapping[str, Any],
                     series: pd.DataFrame) -> Tuple[Path, Path]:
    """Store one validation: a one-row record and its simulated time series (atomic).

    Files: ``<run>/validation/terrain=<t>/seed=<k>.parquet`` and
    ``<run>/validation_series/terrain=<t>/seed=<k>.parquet``; the series is written
    first and its SHA-256 goes into the record, as for solves.
    """
    root = Path(run_dir)
    name = f"seed={int(seed)}.parquet"
    series_path = root / VALIDATION_SERIES / f"terrain={_check_name(terrain)}" / name
    digest = _atomic_write_table(pa.Table.from_pandas(series, preserve_index=False), series_path)
    row = dict(row, terrain=terrain, seed=int(seed), series_sha256=digest)
    record_path_ = root / VALIDATION / f"terrain={terrain}" / name
    _atomic_write_table(_record_table(row), record_path_)
    return record_path_, series_path


def load_validation(run_dir: os.PathLike | str) -> pd.DataFrame:
    """All validation records of a run (empty frame if none)."""
    root = Path(run_dir) / VALIDATION
    tables = [pq.read_table(p) for p in sorted(root.glob("terrain=*/seed=*.parquet"))]
    if not tables:
        return pd.DataFrame()
    return _to_frame(tables)


def load_validation_series(run_dir: os.PathLike | str, terrain: str, seed: int) -> pd.DataFrame:
    """The simulated time series of one validation."""
    path = Path(run_dir) / VALIDATION_SERIES / f"terrain={_check_name(terrain)}" / \
        f"seed={int(seed)}.parquet"
    return pq.read_table(path).to_pandas()
