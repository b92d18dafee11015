"""COT histograms per terrain (the paper's Fig. 6) and COT ECDFs, from a stored sweep.

    python -m analysis.histograms --run runs/table2 --out runs/table2/analysis

``cot_histograms.{png,pdf}``: one panel per terrain, the COT of the verified solves only, the
same bins for every terrain; each panel states how many solves were verified and how many
failed (not verified: IPOPT failure, failed verification, crash or timeout), and marks the
paper's best COT (Table II) and the 0.2 threshold of Sec. V-C.

``cot_ecdf.{png,pdf}``: per terrain, the fraction of *all* solves (seeds) that are verified
with COT <= x, on one axis; a curve ends at the terrain's verified rate.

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

from analysis.common import (load_run, paper_table2, run_parser, study_name,  # noqa: E402
                             terrain_label, terrain_order, verified_mask)
from analysis.table2 import COT_THRESHOLD  # noqa: E402

N_BINS = 30


def _nice(x: float, up: bool = True) -> float:
    """Round x > 0 to 1, 2, 2.5 or 5 times a power of ten (up, or to the nearest)."""
    if not np.isfinite(x) or x <= 0:
        return 1.0
    e = 10.0 ** math.floor(math.log10(x))
    steps = np.array([1.0, 2.0, 2.5, 5.0, 10.0]) * e
    if up:
        return float(steps[np.searchsorted(steps, x * (1 - 1e-12))])
    return float(steps[np.argmin(np.abs(np.log(steps / x)))])


def common_bins(records: pd.DataFrame, n_bins: int = N_BINS,
                cot_max: Optional[float] = None) -> np.ndarray:
    """Bin edges (COT, dimensionless) shared by all terrains.

    Parameters
    ----------
    records : pandas.DataFrame
        One row per solve (``load_records``).
    n_bins : int
        Approximate number of bins: the width is ``upper / n_bins`` rounded to a round
        number (1, 2, 2.5 or 5 times a power of ten).
    cot_max : float, optional
        Upper edge. Default: the 98th percentile of the verified COTs of all terrains
        pooled, rounded up to a round number (so that a few outliers do not flatten every
        histogram; they are counted in the panels); 1.0 when nothing is verified.

    Returns
    -------
    numpy.ndarray
        Increasing edges of equal width w, centred on 0, w, 2w, ... up to past the upper
        edge: a COT at a round value (the uphill gaits' potential-energy floors tan 0.1 ≈
        0.100 and h/d = 0.16) lies inside one bin instead of straddling two.
    """
    if cot_max is None:
        ok = records[verified_mask(records)] if len(records) else records
        cot = ok["cot"].to_numpy(dtype=float) if len(ok) else np.array([])
        cot_max = _nice(float(np.quantile(cot, 0.98))) if len(cot) else 1.0
    width = _nice(float(cot_max) / max(int(n_bins), 1), up=False)
    n = max(math.ceil(float(cot_max) / width - 0.5 - 1e-9), 1)
    return (np.arange(n + 2) - 0.5) * width


def _hist_panel(ax, records: pd.DataFrame, sel: pd.Series, ok: pd.Series, terrain: str,
                bins: np.ndarray, paper: pd.DataFrame, threshold: float) -> int:
    """One terrain's histogram panel; returns its highest bin count."""
    rec = records[sel]
    cot = rec.loc[ok[sel], "cot"].to_numpy(dtype=float)
    n_all, n_ok = len(rec), len(cot)
    inside = cot[cot <= bins[-1]]
    h, _, _ = ax.hist(inside, bins=bins, color="tab:blue", edgecolor="white", linewidth=0.5,
                      label="verified solves")
    if terrain in paper.index:
        ax.axvline(paper.loc[terrain, "cot"], color="tab:red", ls="--", lw=1.2,
                   label="paper's best COT (Table II)")
    ax.axvline(threshold, color="0.4", ls=":", lw=1.0, label=f"COT = {threshold:g}")
    text = [f"verified: {n_ok} / {n_all}", f"failed: {n_all - n_ok}"]
    if n_ok:
        text.append(f"best: {cot.min():.3f}")
    else:
        ax.text(0.5, 0.45, "no verified solve", transform=ax.transAxes, ha="center",
                va="center", fontsize=10, color="0.35",
                bbox={"boxstyle": "round", "fc": "white", "ec": "none"})
    if (cot > bins[-1]).any():
        text.append(f"COT > {bins[-1]:g}: {(cot > bins[-1]).sum()}")
    ax.text(0.97, 0.95, "\n".join(text), transform=ax.transAxes, ha="right", va="top",
            fontsize=8, bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9})
    ax.set_title(terrain_label(terrain), fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    return int(h.max()) if len(h) else 0


def _label_axes(axes, drawn, nrows: int, ncols: int) -> None:
    """Axis labels on the outer panels (and below the lowest drawn panel of each column)."""
    for ax in axes[-1, :]:
        ax.set_xlabel("cost of transport (–)")
    for ax in axes[:, 0]:
        ax.set_ylabel("number of solves")
    # an emptied axis in the last row: label the lowest drawn axis of that column instead
    for j in range(ncols):
        col = [axes[i, j] for i in range(nrows) if axes[i, j] in drawn]
        if col and col[-1] is not axes[-1, j]:
            col[-1].set_xlabel("cost of transport (–)")
            col[-1].tick_params(labelbottom=True)


def _histogram_figure(records: pd.DataFrame, terrains, bins: np.ndarray, ok: pd.Series,
                      threshold: float, title: str):
    """Fig. 6: one histogram panel per terrain on common bins and count axes."""
    paper = paper_table2()
    n = max(len(terrains), 1)
    ncols = min(4, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(max(3.6 * ncols, 7.0), 2.9 * nrows + 0.8),
                             sharex=True, squeeze=False, constrained_layout=True)
    counts_max = 1
    drawn = []
    for ax, terrain in zip(axes.flat, terrains, strict=False):
        sel = records["terrain"] == terrain
        counts_max = max(counts_max, _hist_panel(ax, records, sel, ok, terrain, bins, paper,
                                                 threshold))
        drawn.append(ax)
    for ax in list(axes.flat)[len(terrains):]:
        ax.set_axis_off()
    if not terrains:
        axes.flat[0].text(0.5, 0.5, "no stored solves", ha="center", va="center")
    for ax in drawn:
        ax.set_ylim(0, counts_max * 1.45 + 0.5)  # same count axis: panels comparable
        ax.yaxis.get_major_locator().set_params(integer=True)
    _label_axes(axes, drawn, nrows, ncols)
    if drawn:
        handles, labels = drawn[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=11)
    return fig


def _ecdf_figure(records: pd.DataFrame, terrains, bins: np.ndarray, ok: pd.Series,
                 threshold: float, sweep: str):
    """Per terrain, the fraction of all seeds verified with COT <= x, on one axis."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    cmap = plt.get_cmap("tab10")
    xmax = bins[-1]
    for i, terrain in enumerate(terrains):
        sel = records["terrain"] == terrain
        n_all = int(sel.sum())
        cot = np.sort(records.loc[sel & ok, "cot"].to_numpy(dtype=float))
        # fraction of all seeds verified with COT <= x: a step at every verified COT
        x = np.concatenate([[0.0], cot, [max(xmax, cot[-1] if len(cot) else 0.0)]])
        y = np.concatenate([[0.0], np.arange(1, len(cot) + 1) / n_all,
                            [len(cot) / n_all]])
        ax.step(x, y, where="post", color=cmap(i % 10), lw=1.6,
                label=f"{terrain_label(terrain)} ({len(cot)}/{n_all} verified)")
    ax.axvline(threshold, color="0.4", ls=":", lw=1.0)
    ax.set_xlim(0, xmax)
    ax.set_ylim(-0.02, 1.02)  # a terrain without verified solves stays visible at 0
    ax.set_xlabel("cost of transport (–)")
    ax.set_ylabel("fraction of seeds verified with COT ≤ x")
    ax.set_title(f"Empirical CDF of COT per terrain, sweep '{sweep}'", fontsize=11)
    ax.grid(alpha=0.3)
    if terrains:
        ax.legend(fontsize=8, loc="lower right")
    return fig


def _save(fig, out: Path, stem: str, key: str) -> Dict[str, Path]:
    paths = {f"{key}_png": out / f"{stem}.png", f"{key}_pdf": out / f"{stem}.pdf"}
    fig.savefig(paths[f"{key}_png"], dpi=150)
    fig.savefig(paths[f"{key}_pdf"])
    plt.close(fig)
    return paths


def plot_histograms(records: pd.DataFrame, out_dir, n_bins: int = N_BINS,
                    cot_max: Optional[float] = None, threshold: float = COT_THRESHOLD,
                    title: Optional[str] = None) -> Dict[str, Path]:
    """Fig. 6 style COT histograms, one panel per terrain, plus the COT ECDFs.

    Parameters
    ----------
    records : pandas.DataFrame
        One row per solve (``pipeline.store.load_records``).
    out_dir : path-like
        Output folder (created if needed).
    n_bins : int
        Number of common bins.
    cot_max : float, optional
        Upper bin edge (see :func:`common_bins`); verified COTs above it are counted in
        the panel's text, not drawn.
    threshold : float
        COT threshold line (dimensionless; the paper's 0.2).
    title : str, optional
        Figure title (default: names the sweep).

    Returns
    -------
    dict of str to pathlib.Path
        ``hist_png, hist_pdf, ecdf_png, ecdf_pdf``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    terrains = terrain_order(records["terrain"]) if len(records) else []
    bins = common_bins(records, n_bins, cot_max)
    sweep = study_name(records, "sweep")
    ok_all = verified_mask(records) if len(records) else pd.Series([], dtype=bool)
    width = bins[1] - bins[0]
    title = title or (f"COT of verified solves from random initial guesses, sweep "
                      f"'{sweep}' (bin width {width:.3g})")
    fig = _histogram_figure(records, terrains, bins, ok_all, threshold, title)
    paths = _save(fig, out, "cot_histograms", "hist")
    fig = _ecdf_figure(records, terrains, bins, ok_all, threshold, sweep)
    paths.update(_save(fig, out, "cot_ecdf", "ecdf"))
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.histograms --run runs/<sweep> --out <dir>``."""
    ap = run_parser(__doc__, "analysis")
    ap.add_argument("--bins", type=int, default=N_BINS, help="number of common bins")
    ap.add_argument("--cot-max", type=float, default=None, help="upper bin edge (COT)")
    args = ap.parse_args(argv)
    records = load_run(args.run, args.seeds)
    if records is None:
        return 2
    paths = plot_histograms(records, args.out or args.run / "analysis", args.bins, args.cot_max)
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
