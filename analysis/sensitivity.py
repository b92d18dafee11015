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

import math
import re
import sys
import warnings
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402
from scipy import stats  # noqa: E402

from analysis.common import (load_variant_records, markdown_table, run_parser,  # noqa: E402
                             terrain_label, terrain_order, verified_mask)
from analysis.optima import COT_RTOL, gait_counts  # noqa: E402

REFERENCE = "default"  #: the variant every distance is measured to
COT_LOW = 0.2  #: the paper's Fig. 6 threshold ("more than 100 ... lower than 0.2")
BOOTSTRAP = 999  #: resamples of the Wasserstein-1 interval
LADDER = re.compile(r"^ladder_(\d+)_(.+)$")
MORRIS = re.compile(r"^morris_(\d+)_(\d+)$")


def family(variant: str) -> str:
    """``ladder``, ``morris`` or ``factor``, from the variant's name."""
    return "ladder" if LADDER.match(variant) else "morris" if MORRIS.match(variant) else "factor"


def _cot(sel: pd.DataFrame) -> np.ndarray:
    return pd.to_numeric(sel.loc[verified_mask(sel), "cot"], errors="coerce").to_numpy(float)


def distances(cot: np.ndarray, ref: np.ndarray, seed: int = 0) -> Dict[str, float]:
    """Distances of one COT sample to the reference sample (both verified solves only).

    Returns ``w1`` (Wasserstein-1, COT units; ``w1_rel`` per median reference COT) with a
    95 % percentile bootstrap interval ``w1_lo, w1_hi``, the KS statistic ``ks`` and p-value
    ``ks_p``, and the k-sample Anderson-Darling p-value ``ad_p`` (scipy caps it to [0.001,
    0.25]). KS and AD compare the COTs on a logarithmic grid of the gait tolerance
    (:data:`analysis.optima.COT_RTOL`, 1 %): two seeds that reach the same gait to within
    solver precision are equal there, not a significant difference. NaN where a sample has
    fewer than two solves (or, for AD, a single distinct value in both).
    """
    out = dict.fromkeys(("w1", "w1_rel", "w1_lo", "w1_hi", "ks", "ks_p", "ad_p"), math.nan)
    if len(cot) < 2 or len(ref) < 2:
        return out
    out["w1"] = float(stats.wasserstein_distance(cot, ref))
    out["w1_rel"] = out["w1"] / float(np.median(ref))
    boot = stats.bootstrap((cot, ref), stats.wasserstein_distance, n_resamples=BOOTSTRAP,
                           vectorized=False, method="percentile", rng=seed)
    out["w1_lo"], out["w1_hi"] = (float(v) for v in boot.confidence_interval)
    cot, ref = _grid(cot), _grid(ref)
    ks = stats.ks_2samp(cot, ref)
    out["ks"], out["ks_p"] = float(ks.statistic), float(ks.pvalue)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the capped p-value warns
        try:
            out["ad_p"] = float(stats.anderson_ksamp([cot, ref]).pvalue)
        except ValueError:  # all values identical
            pass
    return out


def _grid(cot: np.ndarray) -> np.ndarray:
    """COT on a logarithmic grid of relative width ``COT_RTOL`` (integers)."""
    return np.round(np.log(cot) / math.log1p(COT_RTOL))


def _rejected_by(rejected: pd.DataFrame) -> str:
    """The residual families that rejected IPOPT successes, most frequent first (``family n``)."""
    if rejected.empty or "failed_checks" not in rejected:
        return ""
    fams = pd.Series([f for text in rejected["failed_checks"].fillna("") for f in
                      str(text).split(",") if f])
    return ", ".join(f"{k} {v}" for k, v in fams.value_counts().head(2).items())


def _rejected(sel: pd.DataFrame) -> pd.DataFrame:
    """IPOPT successes that our verification rejected."""
    ok = verified_mask(sel)
    success = sel["success"].fillna(False).astype(bool) if "success" in sel else ok
    return sel[success & ~ok]


def _rejected_cot(rejected: pd.DataFrame) -> float:
    """Median COT integrated on the interpolants of rejected solves (NaN without any)."""
    col = "cot_integrated" if "cot_integrated" in rejected else "cot"
    cot = pd.to_numeric(rejected.get(col, pd.Series(dtype=float)), errors="coerce").dropna()
    return float(cot.median()) if len(cot) else math.nan


def variant_metrics(sel: pd.DataFrame) -> Dict[str, float]:
    """The metrics of one terrain x variant (a dict, one entry per column).

    ``seeds`` stored solves, ``verified`` and ``verified_rate``, ``rejected`` (IPOPT success,
    verification failed) and ``rejected_by`` (the families that failed, with counts), ``gaits`` (distinct verified gaits, :func:`analysis.optima.gait_counts`)
    and ``basin`` (share of all seeds reaching the best gait), ``best_cot``, ``median_cot``,
    ``frac_low`` (share of verified solves with COT < 0.2), ``spread`` (IQR / median of the
    verified COT), ``rejected_median_cot`` (median COT *integrated on the interpolants* of the
    rejected solves: never mixed into the verified statistics), ``median_iterations`` and
    ``median_wall_s`` over all solves.
    """
    ok = verified_mask(sel)
    cot = _cot(sel)
    success = sel["success"].fillna(False).astype(bool) if "success" in sel else ok
    counts = gait_counts(sel).iloc[0] if len(sel) else None
    q1, med, q3 = (np.percentile(cot, [25, 50, 75]) if len(cot) else (math.nan,) * 3)
    return {"seeds": len(sel), "verified": int(ok.sum()), "verified_rate": float(ok.mean()),
            "rejected": int((success & ~ok).sum()), "rejected_by": _rejected_by(sel[success & ~ok]),
            "gaits": int(counts["n_distinct_gaits"]) if counts is not None else 0,
            "basin": float(counts["frac_best_gait"]) if counts is not None else math.nan,
            "best_cot": float(cot.min()) if len(cot) else math.nan, "median_cot": float(med),
            "frac_low": float((cot < COT_LOW).mean()) if len(cot) else math.nan,
            "spread": float((q3 - q1) / med) if len(cot) else math.nan,
            "rejected_median_cot": _rejected_cot(sel[success & ~ok]),
            "median_iterations": float(pd.to_numeric(sel["iterations"]).median()),
            "median_wall_s": float(pd.to_numeric(sel["wall_s"]).median())}


def factor_table(records: pd.DataFrame) -> pd.DataFrame:
    """:func:`variant_metrics` and :func:`distances` per terrain x factor variant."""
    rows = []
    facts = records[records["variant"].map(family) == "factor"]
    order = list(dict.fromkeys(facts["variant"]))
    order = [REFERENCE] * (REFERENCE in order) + [v for v in order if v != REFERENCE]
    for terrain in terrain_order(facts["terrain"]):
        here = facts[facts["terrain"] == terrain]
        ref = _cot(here[here["variant"] == REFERENCE])
        for variant in order:
            sel = here[here["variant"] == variant]
            if len(sel):  # the reference's distance to itself is left out (NaN)
                far = distances(_cot(sel), ref) if variant != REFERENCE else distances(ref[:0], ref)
                rows.append({"terrain": terrain, "variant": variant, **variant_metrics(sel),
                             **far})
    return pd.DataFrame(rows)


def ladder_table(records: pd.DataFrame) -> pd.DataFrame:
    """:func:`variant_metrics` per rung of the formulation ladder, in rung order."""
    rows = []
    for variant, sel in records[records["variant"].map(family) == "ladder"].groupby("variant"):
        m = LADDER.match(variant)
        for terrain, tsel in sel.groupby("terrain"):
            rows.append({"rung": int(m.group(1)), "variant": variant, "change": m.group(2),
                         "terrain": terrain, **variant_metrics(tsel)})
    return pd.DataFrame(rows).sort_values(["terrain", "rung"]).reset_index(drop=True) \
        if rows else pd.DataFrame()


def _design(records: pd.DataFrame) -> pd.DataFrame:
    """One row per Morris design point: trajectory, point, knob values and the outputs."""
    from pipeline import screening

    rows = []
    for variant, sel in records[records["variant"].map(family) == "morris"].groupby("variant"):
        t, p = (int(g) for g in MORRIS.match(variant).groups())
        config = yaml.safe_load(sel["config_yaml"].dropna().iloc[0]) or {}
        x = screening.design_point(config)
        cot = _cot(sel)
        rows.append({"trajectory": t, "point": p, **dict(zip(screening.problem()["names"], x)),
                     "verified_rate": float(verified_mask(sel).mean()),
                     "median_cot": float(np.median(cot)) if len(cot) else math.nan})
    return pd.DataFrame(rows)


def morris_table(records: pd.DataFrame) -> pd.DataFrame:
    """Morris indices (SALib) of every knob for the verified rate and the median COT.

    Only complete trajectories (k + 1 points) enter; for the median COT also only
    trajectories whose every point has a verified solve (``trajectories`` says how many).
    """
    from SALib.analyze import morris

    from pipeline import screening

    design = _design(records)
    prob = screening.problem()
    per = prob["num_vars"] + 1
    rows = []
    if design.empty:
        return pd.DataFrame()
    for output in ("verified_rate", "median_cot"):
        full = design.groupby("trajectory").filter(
            lambda g: len(g) == per and np.isfinite(g[output]).all())
        full = full.sort_values(["trajectory", "point"])
        if full.empty:
            continue
        res = morris.analyze(prob, full[prob["names"]].to_numpy(), full[output].to_numpy(),
                             num_levels=screening.LEVELS, seed=screening.SEED)
        for i, name in enumerate(prob["names"]):
            rows.append({"output": output, "knob": name, "mu_star": float(res["mu_star"][i]),
                         "sigma": float(res["sigma"][i]),
                         "mu_star_conf": float(res["mu_star_conf"][i]),
                         "trajectories": int(full["trajectory"].nunique())})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ figures
def ecdf_figure(records: pd.DataFrame, out: Path) -> Path:
    """COT ECDFs (verified solves) per terrain, one line per factor variant; dashed, apart:
    the COT integrated on the interpolants of rejected solves (variants with >= 3)."""
    facts = records[records["variant"].map(family) == "factor"]
    terrains = terrain_order(facts["terrain"])
    variants = list(dict.fromkeys(facts["variant"]))
    fig, axes = plt.subplots(1, len(terrains), figsize=(4.8 * len(terrains), 6.6),
                             squeeze=False, constrained_layout=True)
    colors = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(variants), 2)))
    for ax, terrain in zip(axes[0], terrains):
        for variant, color in zip(variants, colors):
            sel = facts[(facts["terrain"] == terrain) & (facts["variant"] == variant)]
            cot = np.sort(_cot(sel))
            if not len(sel):
                continue
            if not len(cot):  # nothing verified: a legend entry only
                ax.plot([], [], color=color, lw=1.2, label=f"{variant} (0/{len(sel)})")
                continue
            # a step ECDF over all seeds of the variant: it ends at the verified rate
            y = np.arange(1, len(cot) + 1) / len(sel)
            ax.step(np.r_[cot[:1], cot], np.r_[0, y], where="post", color=color,
                    lw=2.2 if variant == REFERENCE else 1.2,
                    label=f"{variant} ({len(cot)}/{len(sel)})")
        for variant, color in zip(variants, colors):  # rejected solves, dashed, apart
            sel = facts[(facts["terrain"] == terrain) & (facts["variant"] == variant)]
            rej = _rejected(sel)
            if len(rej) >= 3:
                c = np.sort(pd.to_numeric(rej["cot_integrated"], errors="coerce").dropna())
                ax.step(np.r_[c[:1], c], np.r_[0, np.arange(1, len(c) + 1) / len(sel)],
                        where="post", color=color, lw=1.0, ls="--",
                        label=f"{variant}: rejected ({len(c)}), integrated COT")
        _log_axis(ax, _cot(facts[facts["terrain"] == terrain]))
        ax.axvline(COT_LOW, color="0.4", ls="--", lw=0.8)  # the paper's Fig. 6 threshold
        ax.set_title(terrain_label(terrain))
        ax.set_xlabel("COT (log scale): verified, solid; rejected, dashed (integrated)")
        ax.set_ylabel("fraction of seeds")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    return _save(fig, out / "sensitivity_ecdf")


def _log_axis(ax, cot: np.ndarray) -> None:
    """A log COT axis spanning at least a decade around the data, plain tick labels."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    ax.set_xscale("log")
    if len(cot):
        lo, hi = cot.min() / 1.2, cot.max() * 1.2
        mid = math.sqrt(lo * hi)
        span = max(hi / lo, 10.0)
        ax.set_xlim(mid / math.sqrt(span), mid * math.sqrt(span))
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FormatStrFormatter("%.3g"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def ladder_figure(ladder: pd.DataFrame, out: Path) -> Path:
    """Verified rate (bars) and median IPOPT iterations (line) per rung of the ladder."""
    fig, ax = plt.subplots(figsize=(8.0, 4.2), constrained_layout=True)
    x = np.arange(len(ladder))
    ax.bar(x, ladder["verified_rate"], color="tab:green", alpha=0.7, label="verified rate")
    ax.bar(x, (ladder["verified"] + ladder["rejected"]) / ladder["seeds"], color="none",
           edgecolor="k", lw=0.8, label="IPOPT success (incl. rejected)")
    ax.set_xticks(x, [f"{r}: {c}" for r, c in zip(ladder["rung"], ladder["change"])],
                  rotation=35, ha="right", fontsize=8)
    ax.set_ylabel("fraction of seeds")
    ax.set_ylim(0, 1.05)
    ax2 = ax.twinx()
    ax2.plot(x, ladder["median_iterations"], "o-", color="tab:blue", label="median iterations")
    ax2.set_ylabel("median IPOPT iterations")
    ax2.set_ylim(bottom=0)
    handles = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    ax.legend(handles=handles, loc="upper left", fontsize=8)
    ax.set_title("formulation ladder: paper (0) to the default, one change per rung")
    return _save(fig, out / "sensitivity_ladder")


def morris_figure(table: pd.DataFrame, out: Path) -> Path:
    """Morris mu* against sigma per output (SALib indices)."""
    outputs = list(dict.fromkeys(table["output"]))
    fig, axes = plt.subplots(1, len(outputs), figsize=(5.0 * len(outputs), 4.2), squeeze=False,
                             constrained_layout=True)
    for ax, output in zip(axes[0], outputs):
        sel = table[table["output"] == output]
        ax.errorbar(sel["mu_star"], sel["sigma"], xerr=sel["mu_star_conf"], fmt="o")
        for _, r in sel.iterrows():
            ax.annotate(r["knob"], (r["mu_star"], r["sigma"]), fontsize=8,
                        xytext=(4, 4), textcoords="offset points")
        ax.set_xlabel("mu* (mean |elementary effect|)")
        ax.set_ylabel("sigma (interactions / nonlinearity)")
        ax.set_title(f"{output} ({int(sel['trajectories'].iloc[0])} trajectories)")
        ax.grid(alpha=0.3)
    return _save(fig, out / "sensitivity_morris")


def _save(fig, stem: Path) -> Path:
    fig.savefig(stem.with_suffix(".png"), dpi=130)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
    return stem.with_suffix(".png")


# ------------------------------------------------------------------------------ tables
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
    factors = factor_table(records)
    if not factors.empty:
        factors.to_csv(out / "factors.csv", index=False)
        files["factors"], files["ecdf"] = out / "factors.csv", ecdf_figure(records, out)
        lines += ["## Factors, one at a time", "", factors_markdown(factors), "",
                  "![ECDFs](sensitivity_ecdf.png)", ""]
    ladder = ladder_table(records)
    if not ladder.empty:
        ladder.to_csv(out / "ladder.csv", index=False)
        files["ladder"], files["ladder_fig"] = out / "ladder.csv", ladder_figure(ladder, out)
        lines += ["## Formulation ladder", "", ladder_markdown(ladder), "",
                  "![ladder](sensitivity_ladder.png)", ""]
    morris_t = morris_table(records)
    if not morris_t.empty:
        morris_t.to_csv(out / "morris.csv", index=False)
        files["morris"], files["morris_fig"] = out / "morris.csv", morris_figure(morris_t, out)
        lines += ["## Morris screening of the continuous knobs", "", morris_markdown(morris_t),
                  "", "![Morris](sensitivity_morris.png)", ""]
    (out / "sensitivity.md").write_text("\n".join(lines))
    files["md"] = out / "sensitivity.md"
    return files


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = run_parser(__doc__, "report").parse_args(argv)
    if not Path(args.run).is_dir():
        print(f"error: no run folder {args.run}", file=sys.stderr)
        return 1
    files = write_sensitivity(args.run, args.out)
    for key, path in files.items():
        print(f"{key}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
