"""Table II of the paper from a stored sweep, beside the paper's values.

    python -m analysis.table2 --run runs/table2 --out runs/table2/analysis

One row per terrain: the verified solve of lowest cost of transport (COT) with its seed, step
time, speed and time step per domain (the paper's Table II reports the best of 200 random
guesses), the paper's values (``analysis/paper_table2.csv``), and the sensitivity to the
random guess (Sec. V-C): verified convergence rate, median COT of the verified solves, the
number and fraction of seeds that reach COT < 0.2 (the paper's threshold for Fig. 6 (a)), with
bootstrap 95 % confidence intervals, the number of distinct gaits (local optima) among the
verified solves (``analysis/optima.py``), and the median IPOPT wall time.

Only stored records are read (``pipeline.store.load_records``); nothing is re-solved.
"""
from __future__ import annotations

import sys
import zlib
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from analysis import active, optima
from analysis.common import (load_run, markdown_table, paper_table2, polish_summary, run_parser,
                             terrain_label, terrain_order, verified_mask)

N_RESAMPLES = 2000
COT_THRESHOLD = 0.2
DT_COLUMNS = ("dt_1", "dt_2", "dt_3", "dt_4")


# --------------------------------------------------------------------------------------
# Statistics
# --------------------------------------------------------------------------------------
def _rng(seed: int, terrain: str, stream: int) -> np.random.Generator:
    # one independent, reproducible stream per (terrain, statistic): a terrain's interval
    # does not depend on which other terrains are in the table
    return np.random.default_rng([int(seed), zlib.crc32(terrain.encode()), int(stream)])


def bootstrap_ci(values: Sequence[float], rng: np.random.Generator,
                 statistic: Optional[Callable[[np.ndarray], np.ndarray]] = None,
                 n_resamples: int = N_RESAMPLES, level: float = 0.95) -> Tuple[float, float]:
    """Percentile bootstrap confidence interval of a statistic of i.i.d. values.

    Parameters
    ----------
    values : sequence of float
        The sample, e.g. 0/1 indicators of one terrain's seeds for a rate.
    rng : numpy.random.Generator
        Source of the resampling indices (seeded by the caller for reproducibility).
    statistic : callable, optional
        Maps an array [n_resamples x n] to [n_resamples] along axis 1; the mean (a rate for
        0/1 values) by default.
    n_resamples : int
        Number of bootstrap resamples.
    level : float
        Coverage of the interval (0.95: the 2.5 and 97.5 percentiles).

    Returns
    -------
    (float, float)
        Lower and upper bound; (nan, nan) for an empty sample. For a rate of exactly 0 or 1
        every resample is identical and the interval degenerates to that value.
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return float("nan"), float("nan")
    if statistic is None:
        def statistic(a):
            return a.mean(axis=1)
    idx = rng.integers(0, x.size, size=(int(n_resamples), x.size))
    stats = statistic(x[idx])
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


# --------------------------------------------------------------------------------------
# The table
# --------------------------------------------------------------------------------------
def _terrain_row(terrain: str, rec: pd.DataFrame, paper: pd.DataFrame, threshold: float,
                 seed: int, n_resamples: int,
                 gait_tolerance: Mapping[str, float]) -> Dict[str, object]:
    ok = verified_mask(rec).to_numpy()
    cot = pd.to_numeric(rec["cot"], errors="coerce").to_numpy() if "cot" in rec else \
        np.full(len(rec), np.nan)
    n = len(rec)
    n_ok = int(ok.sum())
    below = ok & (cot < threshold)
    rate_lo, rate_hi = bootstrap_ci(ok.astype(float), _rng(seed, terrain, 0),
                                    n_resamples=n_resamples)
    frac_lo, frac_hi = bootstrap_ci(below.astype(float), _rng(seed, terrain, 1),
                                    n_resamples=n_resamples)
    wall = (pd.to_numeric(rec["wall_s"], errors="coerce") if "wall_s" in rec
            else pd.Series([], dtype=float))
    row: Dict[str, object] = {
        "terrain": terrain,
        "label": terrain_label(terrain),
        "n_solves": n,
        "n_verified": n_ok,
        "verified_rate": n_ok / n if n else np.nan,
        "verified_rate_ci_lo": rate_lo,
        "verified_rate_ci_hi": rate_hi,
        "best_seed": pd.NA,
        "cot": np.nan,
        "paper_cot": np.nan,
        "step_time_s": np.nan,
        "paper_step_time_s": np.nan,
        "speed_mps": np.nan,
        "step_length_m": np.nan,
    }
    for c in DT_COLUMNS:
        row[f"{c}_s"] = np.nan
    for c in DT_COLUMNS:
        row[f"paper_{c}_s"] = np.nan
    if n_ok:
        # lowest COT among verified solves; ties go to the lowest seed
        best = rec[ok].assign(_cot=cot[ok]).sort_values(["_cot", "seed"], kind="stable").iloc[0]
        row.update(best_seed=int(best["seed"]), cot=float(best["cot"]),
                   step_time_s=float(best.get("step_time", np.nan)),
                   speed_mps=float(best.get("speed", np.nan)),
                   step_length_m=float(best.get("step_length", np.nan)))
        for c in DT_COLUMNS:
            row[f"{c}_s"] = float(best.get(c, np.nan))
    if terrain in paper.index:
        p = paper.loc[terrain]
        row["paper_cot"] = float(p["cot"])
        row["paper_step_time_s"] = float(p["step_time_s"])
        for c in DT_COLUMNS:
            row[f"paper_{c}_s"] = float(p[c])
    row.update({
        "cot_median": float(np.median(cot[ok])) if n_ok else np.nan,
        "cot_threshold": float(threshold),
        "n_cot_below": int(below.sum()),
        "frac_cot_below": below.sum() / n if n else np.nan,
        "frac_cot_below_ci_lo": frac_lo,
        "frac_cot_below_ci_hi": frac_hi,
        "n_distinct_gaits": int(optima.assign_gaits(rec, **gait_tolerance).nunique()),
        "wall_s_median": float(wall.median()) if wall.notna().any() else np.nan,
    })
    row.update(polish_summary(rec, ok))
    return row


def table2(records: pd.DataFrame, threshold: float = COT_THRESHOLD, seed: int = 0,
           n_resamples: int = N_RESAMPLES, paper: Optional[pd.DataFrame] = None,
           gait_tolerance: Optional[Mapping[str, float]] = None) -> pd.DataFrame:
    """Table II of a sweep: best verified gait and guess sensitivity per terrain.

    Parameters
    ----------
    records : pandas.DataFrame
        One row per solve, as returned by ``pipeline.store.load_records``.
    threshold : float
        COT threshold (dimensionless) for the "good gait" count; the paper uses 0.2.
    seed : int
        Seed of the bootstrap generators (one stream per terrain and statistic).
    n_resamples : int
        Bootstrap resamples per interval.
    paper : pandas.DataFrame, optional
        The paper's values indexed by terrain (default: ``analysis/paper_table2.csv``).
    gait_tolerance : mapping of str to float, optional
        Keyword arguments of :func:`analysis.optima.assign_gaits` (``cot_rtol``,
        ``step_length_atol`` in m, ``step_time_atol`` in s) for ``n_distinct_gaits``;
        default: that function's defaults (1 %, 5 mm, 5 ms).

    Returns
    -------
    pandas.DataFrame
        One row per terrain present in ``records``, in Table II order. Columns:

        * ``terrain``, ``label``; ``n_solves`` (all stored solves, any status),
          ``n_verified``; ``verified_rate`` (n_verified / n_solves) with its bootstrap 95 %
          interval ``verified_rate_ci_lo``, ``verified_rate_ci_hi``;
        * the verified solve of lowest COT: ``best_seed`` (nullable int), ``cot`` (-),
          ``step_time_s`` (s), ``speed_mps`` (m/s), ``step_length_m`` (m), ``dt_1_s`` ..
          ``dt_4_s`` (s per Hermite-Simpson interval); NaN when no solve is verified;
        * the paper's ``paper_cot``, ``paper_step_time_s``, ``paper_dt_1_s`` ..
          ``paper_dt_4_s`` (NaN for a terrain the paper does not report);
        * ``cot_median`` (median COT of the verified solves), ``cot_threshold``,
          ``n_cot_below`` (verified solves with COT < threshold), ``frac_cot_below``
          (n_cot_below / n_solves) with ``frac_cot_below_ci_lo``, ``frac_cot_below_ci_hi``;
        * ``n_distinct_gaits``: distinct local optima among the verified solves (0 when none
          is verified; see :mod:`analysis.optima`);
        * ``wall_s_median``: median IPOPT wall time over all solves of the terrain (s).
        * ``stage1_cot_median``, ``polished_cot_median``, ``n_polished``: the polish stage of
          issue 12 (:func:`analysis.common.polish_summary`; NaN / NA without one).
        * ``active_bounds``: the bounds active in at least half of the terrain's verified
          solves with their counts, e.g. ``speed 200/200`` (:func:`analysis.active.compact`).

        A terrain without any verified solve gives a row with rate 0 and NaN COT.
    """
    paper = paper_table2() if paper is None else paper
    tol = {"cot_rtol": optima.COT_RTOL, "step_length_atol": optima.STEP_LENGTH_ATOL,
           "step_time_atol": optima.STEP_TIME_ATOL, **dict(gait_tolerance or {})}
    rows: List[Dict[str, object]] = []
    if not records.empty:
        for terrain in terrain_order(records["terrain"]):
            rec = records[records["terrain"] == terrain]
            rows.append(_terrain_row(terrain, rec, paper, threshold, seed, n_resamples, tol))
    columns = list(_terrain_row("_", records.iloc[0:0], paper, threshold, seed, 1, tol).keys())
    df = pd.DataFrame(rows, columns=columns)
    df["best_seed"] = df["best_seed"].astype("Int64")
    counts = active.active_counts(records)
    df["active_bounds"] = pd.Series([active.compact(counts, t) for t in df["terrain"]],
                                    index=df.index, dtype=object)
    for c in ("n_solves", "n_verified", "n_cot_below", "n_distinct_gaits"):
        df[c] = df[c].astype("int64")
    df.attrs["cot_threshold"] = float(threshold)
    df.attrs["gait_tolerance"] = {k: float(v) for k, v in tol.items()}
    df.attrs["bootstrap"] = f"percentile bootstrap, {n_resamples} resamples, seed {seed}"
    return df


# --------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------
def _f(x, fmt: str = "{:.3f}", nan: str = "–") -> str:
    if x is None or x is pd.NA or (isinstance(x, float) and not np.isfinite(x)):
        return nan
    return fmt.format(x)


def _dt_ms(row: pd.Series, prefix: str) -> str:
    vals = [row[f"{prefix}{c}_s"] for c in DT_COLUMNS]
    if all(not np.isfinite(v) for v in vals):
        return "–"
    return ", ".join(_f(v * 1e3, "{:.3g}") for v in vals)


def presentation(df: pd.DataFrame) -> pd.DataFrame:
    """Formatted text version of :func:`table2` (ours beside the paper) for md/LaTeX."""
    thr = df.attrs.get("cot_threshold", df["cot_threshold"].iloc[0] if len(df) else COT_THRESHOLD)
    out = []
    for _, r in df.iterrows():
        out.append({
            "terrain": r["terrain"],
            "best COT (paper)": f"{_f(r['cot'])} ({_f(r['paper_cot'])})",
            "seed": _f(r["best_seed"], "{}"),
            "step time s (paper)": f"{_f(r['step_time_s'], '{:.2f}')} "
                                   f"({_f(r['paper_step_time_s'], '{:.2f}')})",
            "speed m/s": _f(r["speed_mps"], "{:.2f}"),
            "Δt ms": _dt_ms(r, ""),
            "Δt ms paper": _dt_ms(r, "paper_"),
            "verified [95% CI]": f"{r['n_verified']}/{r['n_solves']} = "
                                 f"{_f(r['verified_rate'], '{:.2f}')} "
                                 f"[{_f(r['verified_rate_ci_lo'], '{:.2f}')}, "
                                 f"{_f(r['verified_rate_ci_hi'], '{:.2f}')}]",
            "median COT": _f(r["cot_median"]),
            "stage 1 median COT": _f(r["stage1_cot_median"]),
            "polished": _f(r["n_polished"], "{}"),
            "polished median COT": _f(r["polished_cot_median"]),
            "distinct gaits": _f(r["n_distinct_gaits"], "{}"),
            f"COT < {thr:g} [95% CI]": f"{r['n_cot_below']} = "
                                       f"{_f(r['frac_cot_below'], '{:.2f}')} "
                                       f"[{_f(r['frac_cot_below_ci_lo'], '{:.2f}')}, "
                                       f"{_f(r['frac_cot_below_ci_hi'], '{:.2f}')}]",
            "median wall s": _f(r["wall_s_median"], "{:.1f}"),
        })
    cols = ["terrain", "best COT (paper)", "seed", "step time s (paper)", "speed m/s", "Δt ms",
            "Δt ms paper", "verified [95% CI]", "median COT", "stage 1 median COT", "polished",
            "polished median COT", "distinct gaits", f"COT < {thr:g} [95% CI]", "median wall s"]
    return pd.DataFrame(out, columns=cols)


NOTE = ("Best COT: the verified solve of lowest COT per terrain (the paper: best of 200 random "
        "guesses). Δt: one Hermite-Simpson interval per domain (flat_foot, heel_off, "
        "heel_strike, toe_strike). Rates and fractions are over all stored solves of the "
        "terrain; 95 % intervals by percentile bootstrap over seeds. Median COT: of the "
        "verified gaits as stored (polished where the polish was kept); stage 1: the same "
        "solves' regularised stage-1 COT; polished: solves whose polish was kept, and the "
        "median COT of those that are verified. Median wall "
        "time: IPOPT wall time over all solves. Paper values: Chao & Hur, Table II.")


def note(df: pd.DataFrame) -> str:
    """The definitions under the table: :data:`NOTE` and the distinct-gait criterion."""
    gaits = ("Distinct gaits: local optima among the verified solves. "
             + optima.tolerance_text(df.attrs.get("gait_tolerance")))
    return NOTE.replace(" Paper values", f" {gaits} Paper values")


def active_note(df: pd.DataFrame) -> str:
    """The footnote of active bounds per terrain ('' when no terrain has one)."""
    if "active_bounds" not in df:
        return ""
    items = [f"{r['terrain']}: {r['active_bounds']}" for _, r in df.iterrows()
             if r["active_bounds"] != "–"]
    if not items:
        return ""
    return (f"Active bounds (in ≥ {active.COMPACT_SHARE:.0%} of the verified solves; labels: "
            "pipeline/active.py): " + " — ".join(items) + ".")


def compact(df: pd.DataFrame) -> str:
    """The README's short Table II (markdown): counts, COT medians by stage, step and wall time.

    The cells :func:`presentation` formats already are taken from it, under shorter names.
    """
    p = presentation(df).rename(columns={"polished": "polish kept",
                                         "polished median COT": "median polished",
                                         "stage 1 median COT": "stage 1 median"})
    p["verified"] = [f"{r['n_verified']}/{r['n_solves']}" for _, r in df.iterrows()]
    p["step time s"] = [_f(x, "{:.2f}") for x in df["step_time_s"]]
    p["median wall s"] = [_f(x, "{:.0f}") for x in df["wall_s_median"]]
    return markdown_table(p[["terrain", "verified", "polish kept", "best COT (paper)",
                             "median COT", "median polished", "stage 1 median", "step time s",
                             "median wall s"]]) + "\n"


def to_markdown(df: pd.DataFrame) -> str:
    """The presentation table as GitHub markdown, with a note on definitions."""
    boot = df.attrs.get("bootstrap", "")
    extra = active_note(df)
    return ("# Table II: best gait per terrain and sensitivity to the random guess\n\n"
            + markdown_table(presentation(df)) + f"\n\n{note(df)} ({boot})\n"
            + (f"\n{extra}\n" if extra else ""))


def _tex_escape(s: str) -> str:
    s = str(s)
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"),
                 ("#", r"\#"), ("<", r"$<$"), ("Δt", r"$\Delta t$"), ("–", "--"),
                 ("−", "$-$"), ("α", r"$\alpha$")):
        s = s.replace(a, b)
    return s


def to_latex(df: pd.DataFrame) -> str:
    """The presentation table as a LaTeX ``table`` (booktabs, no package beyond it)."""
    p = presentation(df)
    head = " & ".join(_tex_escape(c) for c in p.columns) + r" \\"
    body = [" & ".join(_tex_escape(v) for v in r) + r" \\" for _, r in p.iterrows()]
    return "\n".join([
        r"% generated by analysis/table2.py; requires \usepackage{booktabs}",
        r"\begin{table*}[t]", r"\centering", r"\scriptsize",
        r"\caption{Best verified gait per terrain beside Chao \& Hur's Table II (in "
        r"parentheses), and sensitivity to the random initial guess. "
        + _tex_escape(note(df).split(" Paper values")[0]) + "}",
        r"\label{tab:table2}",
        r"\begin{tabular}{" + "l" * len(p.columns) + "}", r"\toprule", head, r"\midrule",
        *body, r"\bottomrule", r"\end{tabular}", r"\end{table*}", ""])


def write_table(df: pd.DataFrame, out_dir) -> Dict[str, Path]:
    """Write ``table2.md``, ``table2.csv`` (all numeric columns), ``table2.tex`` and the
    README's short ``table2_compact.md``.

    Parameters
    ----------
    df : pandas.DataFrame
        Output of :func:`table2`.
    out_dir : path-like
        Created if needed.

    Returns
    -------
    dict of str to pathlib.Path
        ``{"md": ..., "csv": ..., "tex": ..., "compact": ...}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "table2.md", "csv": out / "table2.csv", "tex": out / "table2.tex",
             "compact": out / "table2_compact.md"}
    paths["md"].write_text(to_markdown(df), encoding="utf-8")
    paths["compact"].write_text(compact(df), encoding="utf-8")
    df.to_csv(paths["csv"], index=False)  # full precision: the CSV is data
    paths["tex"].write_text(to_latex(df), encoding="utf-8")
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.table2 --run runs/<sweep> --out <dir>``."""
    ap = run_parser(__doc__, "analysis", raw=True)
    ap.add_argument("--threshold", type=float, default=COT_THRESHOLD,
                    help="COT threshold for the good-gait count (default 0.2)")
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    ap.add_argument("--resamples", type=int, default=N_RESAMPLES, help="bootstrap resamples")
    optima.add_tolerance_arguments(ap)
    args = ap.parse_args(argv)
    records = load_run(args.run, args.seeds)
    if records is None:
        return 2
    df = table2(records, threshold=args.threshold, seed=args.seed, n_resamples=args.resamples,
                gait_tolerance=optima.tolerance_kwargs(args))
    paths = write_table(df, args.out or args.run / "analysis")
    print(to_markdown(df))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
