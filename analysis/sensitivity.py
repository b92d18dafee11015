"""Sensitivity attribution (issue 14): what shapes the distribution of local optima.

    python -m pipeline.run experiment=sensitivity           # the stored study
    python -m analysis.sensitivity --run runs/sensitivity --out runs/sensitivity/report

The run folder holds one sub-run per variant (``conf/experiment/sensitivity.yaml``). Three
families, told apart by name: **factors** (one change from the default, e.g. ``guess_bounds``,
``reg_x0.1``), the **ladder** ``ladder_<i>_<rung>`` (from ``formulation=paper`` to the default,
one change at a time) and the **Morris** design ``morris_<trajectory>_<point>``
(:mod:`pipeline.screening`). Writes:

``sensitivity.md`` / ``factors.csv``: per terrain x variant (:func:`variant_metrics`)
verified rate, IPOPT successes that our verification rejected, distinct gaits and the best
gait's basin (:mod:`analysis.optima`), best / median COT, the fraction below 0.2, the spread
(IQR / median), and the distance of its COT distribution to the default's: Wasserstein-1
(``scipy.stats.wasserstein_distance``, 95 % percentile bootstrap interval), two-sample
Kolmogorov-Smirnov and Anderson-Darling p-values (``scipy.stats``). ``ladder.csv``, and
``morris.csv``: mu*, sigma and mu* confidence (SALib) of every knob for the verified rate and
the median COT. Figures: ``sensitivity_ecdf`` (COT ECDFs per terrain, one line per factor),
``sensitivity_ladder`` (verified rate and median iterations per rung), ``sensitivity_morris``
(mu* against sigma).

COT distributions contain **verified solves only**: an unverified solve has no COT here; it
counts in the verified rate, and IPOPT successes that failed verification are counted in
their own column. Only stored records are read; nothing is re-solved.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np
import pandas as pd

from analysis.common import load_variant_records, markdown_table, run_parser
from analysis.sensitivity_plots import ecdf_figure, ladder_figure, morris_figure  # noqa: F401
from analysis.sensitivity_stats import (REFERENCE, distances, factor_table,  # noqa: F401
                                        family, ladder_table, morris_table, variant_metrics)

def _fmt(v, digits: int = 4) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return "–" if v is None or not np.isfinite(v) else f"{v:.{digits}g}"


def factors_markdown(table: pd.DataFrame) -> str:
    """The factor table, one block per terrain (COT columns over verified solves only)."""
    cells = pd.DataFrame({
        "terrain": table["terrain"], "variant": table["variant"],
        "verified": [f"{v}/{n}" for v, n in zip(table["verified"], table["seeds"])],
        "rejected": [f"{n} ({by})" if n else "0" for n, by in
                     zip(table["rejected"], table["rejected_by"])],
        "gaits": table["gaits"], "basin": [_fmt(v, 2) for v in table["basin"]],
        "best COT": [_fmt(v) for v in table["best_cot"]],
        "median COT": [_fmt(v) for v in table["median_cot"]],
        "< 0.2": [_fmt(v, 2) for v in table["frac_low"]],
        "rejected: median COT (int.)": [_fmt(v) for v in table["rejected_median_cot"]],
        "IQR/median": [_fmt(v, 2) for v in table["spread"]],
        "W1 [95 % CI]": [f"{_fmt(w, 3)} [{_fmt(lo, 2)}, {_fmt(hi, 2)}]" for w, lo, hi in
                         zip(table["w1"], table["w1_lo"], table["w1_hi"])],
        "W1 / median": [_fmt(v, 2) for v in table["w1_rel"]],
        "KS p": [_fmt(v, 2) for v in table["ks_p"]], "AD p": [_fmt(v, 2) for v in table["ad_p"]],
        "median it": [_fmt(v, 4) for v in table["median_iterations"]],
        "median s": [_fmt(v, 3) for v in table["median_wall_s"]]})
    return markdown_table(cells)


def ladder_markdown(ladder: pd.DataFrame) -> str:
    cells = pd.DataFrame({
        "rung": ladder["rung"], "change": ladder["change"],
        "verified": [f"{v}/{n}" for v, n in zip(ladder["verified"], ladder["seeds"])],
        "rejected": [f"{n} ({by})" if n else "0" for n, by in
                     zip(ladder["rejected"], ladder["rejected_by"])], "gaits": ladder["gaits"],
        "best COT": [_fmt(v) for v in ladder["best_cot"]],
        "median COT": [_fmt(v) for v in ladder["median_cot"]],
        "median it": [_fmt(v, 4) for v in ladder["median_iterations"]],
        "median s": [_fmt(v, 3) for v in ladder["median_wall_s"]]})
    return markdown_table(cells)


def morris_markdown(table: pd.DataFrame) -> str:
    cells = pd.DataFrame({
        "output": table["output"], "knob": table["knob"],
        "mu*": [_fmt(v, 3) for v in table["mu_star"]],
        "mu* 95 % conf": [_fmt(v, 2) for v in table["mu_star_conf"]],
        "sigma": [_fmt(v, 3) for v in table["sigma"]], "trajectories": table["trajectories"]})
    return markdown_table(cells)


def write_sensitivity(run_dir, out_dir=None) -> Dict[str, Path]:
    """All tables and figures of a stored sensitivity experiment into ``out_dir``."""
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir else run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    records = load_variant_records(run_dir)
    files: Dict[str, Path] = {}
    lines = [f"# Sensitivity attribution: {run_dir.name}", "",
             "COT columns: verified solves only. `rejected`: IPOPT successes that failed "
             "our verification. `basin`: share of all seeds reaching the best gait. W1, KS "
             f"and AD: the COT distribution against `{REFERENCE}` on the same terrain.", ""]
    sections = (  # (name, title, table, markdown, figure(table) -> png)
        ("factors", "Factors, one at a time", factor_table(records), factors_markdown,
         lambda t: ecdf_figure(records, out)),
        ("ladder", "Formulation ladder", ladder_table(records), ladder_markdown,
         lambda t: ladder_figure(t, out)),
        ("morris", "Morris screening of the continuous knobs", morris_table(records),
         morris_markdown, lambda t: morris_figure(t, out)))
    for name, title, table, markdown, figure in sections:
        if table.empty:
            continue
        table.to_csv(out / f"{name}.csv", index=False)
        files[name], files[f"{name}_fig"] = out / f"{name}.csv", figure(table)
        lines += [f"## {title}", "", markdown(table), "",
                  f"![{name}]({files[f'{name}_fig'].name})", ""]
    (out / "sensitivity.md").write_text("\n".join(lines))
    files["md"] = out / "sensitivity.md"
    return files


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = run_parser(__doc__, "report", seeds=False).parse_args(argv)
    if not Path(args.run).is_dir():
        print(f"error: no run folder {args.run}", file=sys.stderr)
        return 1
    files = write_sensitivity(args.run, args.out)
    for key, path in files.items():
        print(f"{key}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
