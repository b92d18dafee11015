"""The active-bound summary of a stored sweep: per terrain, how often each bound is active.

    python -m analysis.active --run runs/table2      # prints the table, writes active_bounds.md/csv

Each record stores the labels of the bounds and inequalities active at its solution
(``active_bounds``, :mod:`pipeline.active` defines the labels). Counted over the verified
solves of each terrain, e.g. "speed 200/200" on flat ground: the bound shaped every
reported gait. Records without the column (older runs) are counted as unknown, not as
"none active". Only stored records are read.
"""
from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path
from typing import Dict, Optional, Sequence, Set

import pandas as pd

from analysis.common import load_run, markdown_table, run_parser, terrain_order, verified_mask
from pipeline.store import active_bounds

#: Labels active in at least this fraction of a terrain's verified solves go into the
#: compact Table II summary.
COMPACT_SHARE = 0.5


def _label_counts(reports) -> Dict[str, int]:
    """How many of the reports (tuples of labels) hold each label."""
    return dict(Counter(label for rep in reports for label in rep))


def active_counts(records: pd.DataFrame) -> pd.DataFrame:
    """How many verified solves of each terrain have each bound active.

    Parameters
    ----------
    records : pandas.DataFrame
        ``pipeline.store.load_records`` output.

    Returns
    -------
    pandas.DataFrame
        One row per (terrain, label) with a count > 0, terrains in Table II order and labels
        by descending count then name. Columns ``terrain``, ``label``, ``n_active`` (verified
        solves with the label active), ``n_reported`` (verified solves with a stored report),
        ``n_verified``, ``share`` (n_active / n_reported).
    """
    cols = ["terrain", "label", "n_active", "n_reported", "n_verified", "share"]
    if records.empty:
        return pd.DataFrame(columns=cols)
    ok = verified_mask(records)
    labels = active_bounds(records)
    rows = []
    for terrain in terrain_order(records["terrain"]):
        mine = ok & (records["terrain"] == terrain)
        reports = [v for v in labels[mine] if v is not None]
        counts = _label_counts(reports)
        for label, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
            rows.append((terrain, label, n, len(reports), int(mine.sum()), n / len(reports)))
    df = pd.DataFrame(rows, columns=cols)
    for c in ("n_active", "n_reported", "n_verified"):
        df[c] = df[c].astype("int64")
    return df


def majority(records: pd.DataFrame, min_share: float = COMPACT_SHARE) -> Optional[Set[str]]:
    """Labels active in at least ``min_share`` of the records with a stored report.

    Returns None when no record has a report (older runs, or no solution).
    """
    reports = [v for v in active_bounds(records) if v is not None]
    if not reports:
        return None
    counts = _label_counts(reports)
    return {label for label, n in counts.items() if n >= min_share * len(reports)}


def difference(records: pd.DataFrame, reference: pd.DataFrame,
               min_share: float = COMPACT_SHARE) -> str:
    """How one group of solves differs from another in what bounds it, as text.

    ``+label``: active in at least ``min_share`` of ``records`` but not of ``reference``;
    ``-label``: the other way round. E.g. one gait against the terrain's best gait:
    ``+duration_lower:toe_strike +torso_pitch -duration_upper:flat_foot``. ``"="`` when the
    two majorities agree, ``"–"`` when either group has no stored report.
    """
    return label_difference(majority(records, min_share), majority(reference, min_share))


def label_difference(mine: Optional[Set[str]], ref: Optional[Set[str]]) -> str:
    """:func:`difference` of two :func:`majority` sets (None: no report)."""
    if mine is None or ref is None:
        return "–"
    diff = [f"+{x}" for x in sorted(mine - ref)] + [f"-{x}" for x in sorted(ref - mine)]
    return " ".join(diff) or "="


def compact(counts: pd.DataFrame, terrain: str, min_share: float = COMPACT_SHARE) -> str:
    """One terrain's frequent active bounds as text, e.g. ``speed 200/200; step_length 12/200``.

    Labels active in at least ``min_share`` of the terrain's reported verified solves; "–"
    when none (or no report is stored).
    """
    mine = counts[(counts["terrain"] == terrain) & (counts["share"] >= min_share)]
    if mine.empty:
        return "–"
    return "; ".join(f"{r.label} {r.n_active}/{r.n_reported}" for r in mine.itertuples())


def summary_line(counts: pd.DataFrame, label: str, terrain: str) -> str:
    """E.g. ``speed bound active in 200/200 flat solves`` (verified solves with a report)."""
    mine = counts[(counts["terrain"] == terrain)]
    n = int(mine["n_reported"].iloc[0]) if len(mine) else 0
    hit = mine[mine["label"] == label]
    k = int(hit["n_active"].iloc[0]) if len(hit) else 0
    return f"{label} bound active in {k}/{n} {terrain} solves"


def to_markdown(counts: pd.DataFrame) -> str:
    """A table terrain x label: "k/n" verified solves with the bound active."""
    head = ("# Active bounds per terrain\n\nVerified solves (with a stored report) at which "
            "each bound or inequality is active (labels: `pipeline/active.py`).\n\n")
    if counts.empty:
        return head + "No verified solve with a stored active-bound report.\n"
    table = counts.assign(**{"active in": [f"{a}/{n}" for a, n in
                                           zip(counts["n_active"], counts["n_reported"])]})
    table = table.pivot(index="label", columns="terrain", values="active in")
    order = counts.groupby("label")["n_active"].sum().sort_values(ascending=False, kind="stable")
    table = table.reindex(order.index)[terrain_order(counts["terrain"])].fillna("0")
    return head + markdown_table(table.reset_index()) + "\n"


def write_active(counts: pd.DataFrame, out_dir) -> Dict[str, Path]:
    """Write ``active_bounds.md`` and ``active_bounds.csv``; returns ``{"md": .., "csv": ..}``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "active_bounds.md", "csv": out / "active_bounds.csv"}
    paths["md"].write_text(to_markdown(counts), encoding="utf-8")
    counts.to_csv(paths["csv"], index=False)
    return paths


def write_summary(records: pd.DataFrame, out_dir) -> Dict[str, Path]:
    """:func:`active_counts` of ``records`` written by :func:`write_active`."""
    return write_active(active_counts(records), out_dir)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.active --run runs/<sweep> [--out <dir>]``."""
    args = run_parser(__doc__, "analysis", raw=True).parse_args(argv)
    records = load_run(args.run, args.seeds)
    if records is None:
        return 2
    counts = active_counts(records)
    paths = write_active(counts, args.out or args.run / "analysis")
    print(to_markdown(counts))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
