"""Cost of transport against walking speed, from a stored variant experiment (issue 12, item 5).

    python -m pipeline.run experiment=speed                 # one sub-run per speed bound
    python -m analysis.speed --run runs/speed --out runs/speed/report

The run folder holds one sub-run per variant (``<run>/<variant>/records/...``, see
:mod:`pipeline.variants`); each variant's speed is the lower bound on the average speed over
the step, ``formulation.min_speed`` (m/s), read from the stored configuration of its records
(``config_yaml``). Per terrain and speed bound, over the verified solves only (unverified ones
count in the verified rate and nowhere else):

``cot_speed.{png,pdf}``: best and median COT against the speed bound, stage 1's median COT
where the solves were polished (issue 12), the verified rate on a second axis (annotated
verified/seeds). ``cot_speed.md`` / ``cot_speed.csv``: speed bound, verified/seeds, best
COT, median COT, stage 1's median COT, polishes kept, and the median achieved speed, step
time and step length of the verified solves.

Only stored records are read (``pipeline.store.load_records``); nothing is re-solved.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from analysis.common import (load_variant_records, markdown_table, polish_summary,  # noqa: E402
                             run_parser, terrain_label, terrain_order, verified_mask)

#: The columns of :func:`speed_table` (units in the names' docs there).
TABLE_COLUMNS = ("terrain", "variant", "min_speed", "seeds", "verified", "best_cot",
                 "median_cot", "stage1_cot_median", "n_polished", "median_speed",
                 "median_step_time", "median_step_length")


def speed_bound(config_yaml) -> float:
    """``formulation.min_speed`` (m/s) of a stored ``config_yaml``; NaN when unbounded or absent."""
    if not isinstance(config_yaml, str) or not config_yaml.strip():
        return math.nan
    value = (yaml.safe_load(config_yaml) or {}).get("formulation", {}).get("min_speed")
    return math.nan if value is None else float(value)


def load_variants(run_dir) -> pd.DataFrame:
    """The records of every sub-run of a variant experiment, with ``variant`` and ``min_speed``.

    Parameters
    ----------
    run_dir : path-like
        ``<paths.runs>/<sweep.name>``: its sub-folders holding ``records/`` are the variants.

    Returns
    -------
    pandas.DataFrame
        One row per solve; ``variant`` is the sub-folder's name, ``min_speed`` (m/s) the
        variant's speed bound (NaN: none). Empty when no sub-run holds a record.
    """
    recs = load_variant_records(run_dir)
    yaml_col = recs["config_yaml"] if "config_yaml" in recs else pd.Series(None, recs.index)
    recs["min_speed"] = [speed_bound(t) for t in yaml_col]
    return recs


def _median(values: pd.Series) -> float:
    values = pd.to_numeric(values, errors="coerce").dropna()
    return float(values.median()) if len(values) else math.nan


def speed_table(records: pd.DataFrame) -> pd.DataFrame:
    """Per terrain and variant: verified rate, best and median COT, medians of the gaits.

    Parameters
    ----------
    records : pandas.DataFrame
        :func:`load_variants` output.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TABLE_COLUMNS`: ``min_speed`` (m/s, the bound), ``seeds`` (solves
        stored), ``verified`` (count), ``best_cot`` and ``median_cot`` (dimensionless) and
        ``median_speed`` (m/s), ``median_step_time`` (s), ``median_step_length`` (m) over the
        verified solves (NaN when none); ``stage1_cot_median``, the median over the verified
        solves of stage 1's COT before the polish, and ``n_polished``, the solves that kept
        their polish (NaN / NA without a polish stage; :func:`analysis.common.polish_summary`). Sorted by terrain (Table II order), then speed bound.
    """
    rows = []
    if records.empty:
        return pd.DataFrame(columns=list(TABLE_COLUMNS))
    ok = verified_mask(records)
    for (terrain, variant), sel in records.groupby(["terrain", "variant"], sort=False):
        sel_ok = ok.loc[sel.index]
        good = sel[sel_ok]
        cot = pd.to_numeric(good["cot"], errors="coerce")
        rows.append({"terrain": terrain, "variant": variant,
                     "min_speed": float(sel["min_speed"].iloc[0]), "seeds": len(sel),
                     "verified": len(good), "best_cot": float(cot.min()) if len(good) else math.nan,
                     "median_cot": _median(cot), **polish_summary(sel, sel_ok),
                     "median_speed": _median(good.get("speed")),
                     "median_step_time": _median(good.get("step_time")),
                     "median_step_length": _median(good.get("step_length"))})
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    order = {t: i for i, t in enumerate(terrain_order(table["terrain"]))}
    table["_t"] = table["terrain"].map(order)
    return table.sort_values(["_t", "min_speed", "variant"]).drop(columns="_t").reset_index(
        drop=True)


def _fmt(value: float, digits: int) -> str:
    return "–" if not np.isfinite(value) else f"{value:.{digits}f}"


def to_markdown(table: pd.DataFrame) -> str:
    """:func:`speed_table` as a Markdown table (COT to 4 digits, speeds and times to 3)."""
    cells = pd.DataFrame({
        "terrain": table["terrain"], "variant": table["variant"],
        "speed bound (m/s)": [("none" if not np.isfinite(v) else f"{v:.2f}")
                              for v in table["min_speed"]],
        "verified/seeds": [f"{v}/{n}" for v, n in zip(table["verified"], table["seeds"])],
        "best COT": [_fmt(v, 4) for v in table["best_cot"]],
        "median COT": [_fmt(v, 4) for v in table["median_cot"]],
        "stage 1 median COT": [_fmt(v, 4) for v in table["stage1_cot_median"]],
        "polished": ["–" if pd.isna(v) else str(int(v)) for v in table["n_polished"]],
        "median speed (m/s)": [_fmt(v, 3) for v in table["median_speed"]],
        "median step time (s)": [_fmt(v, 3) for v in table["median_step_time"]],
        "median step length (m)": [_fmt(v, 3) for v in table["median_step_length"]]})
    return markdown_table(cells)


def _figure(table: pd.DataFrame, title: str):
    """Best (solid) and median (dashed) COT against the speed bound; verified rate (dotted)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    rate_ax = ax.twinx()
    cmap = plt.get_cmap("tab10")
    bounded = table[np.isfinite(table["min_speed"].astype(float))]
    for i, terrain in enumerate(dict.fromkeys(bounded["terrain"])):
        t = bounded[bounded["terrain"] == terrain]
        color, label = cmap(i % 10), terrain_label(terrain)
        ax.plot(t["min_speed"], t["best_cot"], "o-", color=color, lw=1.6, label=f"{label}: best")
        ax.plot(t["min_speed"], t["median_cot"], "s--", color=color, lw=1.2, mfc="none",
                label=f"{label}: median")
        if np.isfinite(t["stage1_cot_median"].astype(float)).any():  # a polished experiment
            ax.plot(t["min_speed"], t["stage1_cot_median"], "x-.", color=color, lw=0.9,
                    alpha=0.55, label=f"{label}: stage 1 median (regularised)")
        rate = t["verified"] / t["seeds"]
        rate_ax.plot(t["min_speed"], rate, "^:", color=color, alpha=0.6, lw=1.0, ms=4,
                     label=f"{label}: verified rate")
        for x, r, v, n in zip(t["min_speed"], rate, t["verified"], t["seeds"]):
            rate_ax.annotate(f"{v}/{n}", (x, r), textcoords="offset points", xytext=(0, 4),
                             ha="center", fontsize=7, color="0.35")
    rate_ax.set_ylim(0, 1.1)
    rate_ax.set_ylabel("verified rate (dotted; verified/seeds)")
    cot_max = np.nanmax(bounded[["best_cot", "median_cot", "stage1_cot_median"]].to_numpy(float),
                        initial=0.0)
    ax.set_ylim(0, 1.15 * cot_max if cot_max > 0 else 1.0)
    ax.set_xlabel("lower bound on the average speed, formulation.min_speed (m/s)")
    ax.set_ylabel("cost of transport of verified solves (–)")
    ax.set_title(title, fontsize=11)
    ax.grid(alpha=0.3)
    if len(bounded):
        lines = ax.get_legend_handles_labels()
        rates = rate_ax.get_legend_handles_labels()
        ax.legend(lines[0] + rates[0], lines[1] + rates[1], fontsize=8, loc="center left")
    return fig


def write_speed(run_dir, out_dir=None, records: Optional[pd.DataFrame] = None) -> Dict[str, Path]:
    """Figure, Markdown and CSV table of COT against speed of a variant experiment.

    Parameters
    ----------
    run_dir : path-like
        The experiment's folder (``runs/speed``).
    out_dir : path-like, optional
        Output folder (default ``<run_dir>/report``; created if needed).
    records : pandas.DataFrame, optional
        :func:`load_variants` output, if already loaded.

    Returns
    -------
    dict of str to pathlib.Path
        ``speed_png, speed_pdf, speed_md, speed_csv``.
    """
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    records = load_variants(run_dir) if records is None else records
    table = speed_table(records)
    paths = {"speed_png": out / "cot_speed.png", "speed_pdf": out / "cot_speed.pdf",
             "speed_md": out / "cot_speed.md", "speed_csv": out / "cot_speed.csv"}
    fig = _figure(table, f"COT against speed, experiment '{run_dir.name}' "
                         f"({int(table['seeds'].max()) if len(table) else 0} seeds per speed)")
    fig.savefig(paths["speed_png"], dpi=150)
    fig.savefig(paths["speed_pdf"])
    plt.close(fig)
    paths["speed_md"].write_text(to_markdown(table) + "\n")
    table.to_csv(paths["speed_csv"], index=False)
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.speed --run runs/speed --out <dir>``."""
    ap = run_parser(__doc__, "report", seeds=False)
    args = ap.parse_args(argv)
    if not args.run.is_dir():
        print(f"error: no run folder {args.run}", file=sys.stderr)
        return 2
    records = load_variants(args.run)
    if records.empty:
        print(f"error: no stored records in the sub-runs of {args.run}", file=sys.stderr)
        return 2
    paths = write_speed(args.run, args.out, records)
    print(to_markdown(speed_table(records)))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
