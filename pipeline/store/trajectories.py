"""The long trajectory table of a solve: one row per node, one column per component.

Written by :func:`pipeline.store.write.write_result` before the solve's record; read back
only for solves whose record holds the file's SHA-256, so that an orphan (a write
interrupted before its record) or damaged trajectory is never mistaken for a result.
"""
from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, NamedTuple, Optional

import numpy as np
import pandas as pd

from pipeline.config import Config
from pipeline.robot import build_geometry
from pipeline.schedule import ContactSchedule, trajectory_node_counts
from pipeline.store.atomic import read_table, sha256, to_frame
from pipeline.store.layout import trajectory_path
from pipeline.store.records import scan_tables, warn_corrupt

ID_COLUMNS = ("terrain", "seed", "domain", "domain_name", "node", "time")
# Per-contact column groups of the long table, in column order.
_CONTACT_GROUPS = ("lam_n", "lam_t", "lam_tm", "lam_tp", "gam_t", "gam_n")
_CONTACT_BLOCKS = ("lam_n", "lam_tm", "lam_tp", "gam_t", "gam_n")  # lam_t is derived


class _Names(NamedTuple):
    """Column-name parts of one configuration, in column order."""

    coords: List[str]    # generalized coordinates (q, dq, ddq)
    joints: List[str]    # actuated joints (u, pow_pos, pow_neg)
    contacts: List[str]  # schedule contacts (lam_*, gam_*, imp_*)
    domains: List[str]   # domain names
    n_nodes: int         # nodes of the whole step (rows of the table)


def _names(cfg: Config, domain: np.ndarray) -> _Names:
    geom = build_geometry(cfg.robot)  # the trajectory's own mesh (trajectory_node_counts)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, trajectory_node_counts(domain))
    coords = list(geom.coord_names)
    return _Names(coords, [coords[i] for i in geom.actuated], list(sched.contacts),
                  [d.name for d in sched.domains], int(sum(sched.node_counts)))


def _check_shapes(traj: Mapping[str, np.ndarray], names: _Names) -> None:
    """Raise ValueError unless every block of ``traj`` has the shape ``names`` implies."""
    n_nodes = names.n_nodes
    nc, nj, nk, nd = len(names.coords), len(names.joints), len(names.contacts), len(names.domains)
    expected = {"q": (n_nodes, nc), "dq": (n_nodes, nc), "ddq": (n_nodes, nc),
                "u": (n_nodes, nj), "pow_pos": (n_nodes, nj), "pow_neg": (n_nodes, nj),
                "imp_t": (nk, nd), "imp_n": (nk, nd), "dt": (1, nd), "step": (1, 1),
                "t": (n_nodes,), "domain": (n_nodes,), "node": (n_nodes,)}
    expected.update({k: (n_nodes, nk) for k in _CONTACT_BLOCKS})
    for key, shape in expected.items():
        if key not in traj:
            raise ValueError(f"trajectory lacks {key!r}")
        if np.shape(traj[key]) != shape:
            raise ValueError(f"trajectory[{key!r}] has shape {np.shape(traj[key])}, "
                             f"the configuration implies {shape}")


def _f64(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64)


def _value_columns(traj: Mapping[str, np.ndarray], names: _Names,
                   domain: np.ndarray) -> Dict[str, np.ndarray]:
    """The float64 columns after :data:`ID_COLUMNS`, in column order."""
    n_nodes = len(domain)
    first = np.asarray(traj["node"]).astype(np.int32) == 0
    cols: Dict[str, np.ndarray] = {}
    for block in ("q", "dq", "ddq"):
        for j, c in enumerate(names.coords):
            cols[f"{block}_{c}"] = _f64(traj[block][:, j])
    for j, c in enumerate(names.joints):
        cols[f"u_{c}"] = _f64(traj["u"][:, j])
    lam_t = _f64(traj["lam_tp"]) - _f64(traj["lam_tm"])
    for group in _CONTACT_GROUPS:
        values = lam_t if group == "lam_t" else _f64(traj[group])
        for i, c in enumerate(names.contacts):
            cols[f"{group}_{c}"] = values[:, i]
    for block in ("pow_pos", "pow_neg"):
        for j, c in enumerate(names.joints):
            cols[f"{block}_{c}"] = _f64(traj[block][:, j])
    for block in ("imp_t", "imp_n"):
        imp = _f64(traj[block])
        for i, c in enumerate(names.contacts):
            col = np.full(n_nodes, np.nan)
            # the impulse into domain n acts at its first node (eq. 7)
            col[first] = imp[i, domain[first]]
            cols[f"{block}_{c}"] = col
    cols["dt"] = _f64(traj["dt"]).ravel()[domain]
    cols["step_length"] = np.full(n_nodes, float(np.asarray(traj["step"]).ravel()[0]))
    return cols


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

    Raises
    ------
    ValueError
        If a block is missing or its shape disagrees with ``cfg`` at the trajectory's mesh.
    """
    if "domain" not in traj:
        raise ValueError("trajectory lacks 'domain'")
    names = _names(cfg, traj["domain"])
    n_nodes = names.n_nodes
    _check_shapes(traj, names)
    domain = np.asarray(traj["domain"]).astype(np.int32)
    cols: Dict[str, Any] = {
        "terrain": pd.Series([str(terrain)] * n_nodes, dtype=str),
        "seed": np.full(n_nodes, int(seed), dtype=np.int64),
        "domain": domain,
        "domain_name": pd.Series([names.domains[d] for d in domain], dtype=str),
        "node": np.asarray(traj["node"]).astype(np.int32),
        "time": np.asarray(traj["t"], dtype=np.float64),
    }
    cols.update(_value_columns(traj, names, domain))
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


def _empty_trajectories() -> pd.DataFrame:
    return pd.DataFrame({"terrain": pd.Series([], dtype=str),
                         "seed": pd.Series([], dtype=np.int64),
                         "domain": pd.Series([], dtype=np.int32),
                         "domain_name": pd.Series([], dtype=str),
                         "node": pd.Series([], dtype=np.int32),
                         "time": pd.Series([], dtype=np.float64)})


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
    valid, corrupt = scan_tables(Path(run_dir))
    warn_corrupt(corrupt)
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
            if sha and sha256(path) != sha:
                bad.append((path, "does not match its record's SHA-256"))
                continue
            tables.append(read_table(path))
        except Exception as exc:
            bad.append((path, f"unreadable ({type(exc).__name__}: {exc})"))
    if bad:
        warnings.warn("skipping trajectory file(s): "
                      + "; ".join(f"{p} ({why})" for p, why in bad), RuntimeWarning,
                      stacklevel=2)
    if not tables:
        return _empty_trajectories()
    return to_frame(tables).reset_index(drop=True)
