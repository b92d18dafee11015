"""Helpers shared by the analysis scripts: terrain order, the paper's Table II, best solves.

Everything here reads stored runs only (through :mod:`pipeline.store`); nothing re-solves.
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
import pandas as pd

from pipeline.config import Config
from pipeline.compose import compose
from pipeline.store import (best_solves, node_counts, record_config,  # noqa: F401
                            verified_mask)  # (re-exported)

PAPER_CSV = Path(__file__).resolve().parent / "paper_table2.csv"

#: The terrains of Table II in the paper's order; other terrains follow alphabetically.
PAPER_TERRAINS = ("flat", "ramp_down_0.1", "ramp_down_0.2", "ramp_up_0.1", "ramp_up_0.2",
                  "stair_down", "stair_up")

#: Human-readable terrain labels for figures and tables.
TERRAIN_LABELS = {
    "flat": "flat ground",
    "ramp_down_0.1": "ramp descent, α = −0.1 rad",
    "ramp_down_0.2": "ramp descent, α = −0.2 rad",
    "ramp_up_0.1": "ramp ascent, α = 0.1 rad",
    "ramp_up_0.2": "ramp ascent, α = 0.2 rad",
    "stair_down": "stair descent, h = −0.1 m",
    "stair_up": "stair ascent, h = 0.08 m",
    "ramp_down_5deg": "ramp descent, α = −5°",
}


def terrain_label(name: str) -> str:
    """Readable label of a terrain (the name itself when unknown)."""
    return TERRAIN_LABELS.get(name, name)


def terrain_order(names) -> List[str]:
    """Terrain names in Table II order, unknown ones appended alphabetically.

    Parameters
    ----------
    names : iterable of str
        Terrain names (duplicates allowed).

    Returns
    -------
    list of str
        Unique names, paper order first.
    """
    names = {str(n) for n in names}
    known = [t for t in PAPER_TERRAINS if t in names]
    return known + sorted(names - set(known))


def paper_table2(path: Path = PAPER_CSV) -> pd.DataFrame:
    """The paper's Table II (Chao & Hur), indexed by terrain name.

    Returns
    -------
    pandas.DataFrame
        Index ``terrain``; columns ``description``, ``cot`` (-), ``step_time_s`` (s) and
        ``dt_1 .. dt_4`` (s, one Hermite-Simpson interval per domain).
    """
    return pd.read_csv(path, comment="#").set_index("terrain")


def best_record(best: pd.DataFrame, terrain: str) -> pd.Series:
    """One row of :func:`best_solves` as a record again (with its ``terrain`` entry).

    Parameters
    ----------
    best : pandas.DataFrame
        Output of :func:`best_solves` (indexed by terrain).
    terrain : str
        A terrain of ``best.index``.

    Returns
    -------
    pandas.Series
        A copy of the row, with ``terrain`` set, as ``load_records`` gives it.
    """
    rec = best.loc[terrain].copy()
    rec["terrain"] = terrain
    return rec


def markdown_table(df: pd.DataFrame) -> str:
    """A DataFrame as a GitHub markdown table (cells as ``str``; no index, no dependency).

    Parameters
    ----------
    df : pandas.DataFrame
        Already formatted cells (any type, converted with ``str``).

    Returns
    -------
    str
        Header, separator and one line per row, without a trailing newline.
    """
    lines = ["| " + " | ".join(str(c) for c in df.columns) + " |",
             "|" + "|".join("---" for _ in df.columns) + "|"]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(str(v) for v in r) + " |")
    return "\n".join(lines)


def run_parser(doc: str, default_out: str = "analysis", raw: bool = False,
               seeds: bool = True):
    """An argument parser with the ``--run`` and ``--out`` options every analysis CLI takes.

    Parameters
    ----------
    doc : str
        The module docstring; its first paragraph is the description.
    default_out : str
        Output sub-folder of the run directory when ``--out`` is not given.
    raw : bool
        Keep the description's line breaks.
    seeds : bool
        Add ``--seeds N`` (only seeds 0..N-1 of every terrain; see :func:`load_run`).
    """
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser(
        description=doc.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter if raw else argparse.HelpFormatter)
    ap.add_argument("--run", required=True, type=Path, help="run directory runs/<sweep>")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"output folder (default <run>/{default_out})")
    if seeds:
        ap.add_argument("--seeds", type=int, default=None, metavar="N",
                        help="only seeds 0..N-1 of every terrain, e.g. a balanced snapshot "
                             "of a study that is still running (default: every stored seed)")
    return ap


def load_variant_records(run_dir) -> pd.DataFrame:
    """The records of every sub-run of a variant experiment, with a ``variant`` column.

    Parameters
    ----------
    run_dir : path-like
        ``<paths.runs>/<sweep.name>`` of an experiment with ``sweep.variants``: each
        sub-folder holding ``records/`` is one variant (:mod:`pipeline.variants`).

    Returns
    -------
    pandas.DataFrame
        One row per solve, ``variant`` = the sub-folder's name (whatever the records say);
        empty (with ``terrain, seed, variant, verified, cot``) when no sub-run holds a record.
    """
    from pipeline.store import RECORDS, load_records

    frames = []
    for sub in sorted(p for p in Path(run_dir).iterdir() if (p / RECORDS).is_dir()):
        recs = load_records(sub)
        if not recs.empty:
            recs["variant"] = sub.name
            frames.append(recs)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["terrain", "seed", "variant", "verified", "cot"])


def study_name(records: pd.DataFrame, default: str) -> str:
    """The sweep name most of ``records`` were solved under (``default`` if none).

    A run folder can hold records solved by another sweep of the same config hash (the
    validation run's seeds copied into the Table II study): the figures name the study.
    """
    if "sweep" not in records or not len(records):
        return default
    return str(records["sweep"].astype(str).value_counts().idxmax())


def polish_summary(rec: pd.DataFrame, ok) -> Dict[str, object]:
    """Stage 1's median COT over the verified solves (``ok``: a boolean mask of ``rec``'s
    rows), the median COT of the verified solves that kept their polish, and how many
    solves kept it (issue 12); NaN / NA for records of solves without a polish stage."""
    if "stage1_cot" not in rec or "polish_status" not in rec:
        return {"stage1_cot_median": np.nan, "polished_cot_median": np.nan,
                "n_polished": pd.NA}
    ok = np.asarray(ok, bool)
    polished = (rec["polish_status"] == "polished").to_numpy()
    stage1 = pd.to_numeric(rec["stage1_cot"], errors="coerce").to_numpy()[ok]
    cot = pd.to_numeric(rec["cot"], errors="coerce").to_numpy()[ok & polished]
    return {"stage1_cot_median": _nanmedian(stage1), "polished_cot_median": _nanmedian(cot),
            "n_polished": int(polished.sum())}


def _nanmedian(values: np.ndarray) -> float:
    return float(np.nanmedian(values)) if np.isfinite(values).any() else np.nan


def load_run(run_dir, seeds: Optional[int] = None):
    """The records of a run, or None (with a message on stderr) when there are none.

    Parameters
    ----------
    run_dir : path-like
        The run directory.
    seeds : int, optional
        Keep only seeds ``0 .. seeds-1`` of every terrain (``--seeds``).
    """
    import sys

    from pipeline.store import load_records

    records = load_records(run_dir)
    if seeds is not None and not records.empty:
        if seeds < 1:
            print(f"error: --seeds must be >= 1, got {seeds}", file=sys.stderr)
            return None
        records = records[records["seed"] < seeds].reset_index(drop=True)
    if records.empty:
        print(f"error: no stored records under {run_dir}"
              + (f" with a seed below {seeds}" if seeds is not None else ""), file=sys.stderr)
        return None
    return records
