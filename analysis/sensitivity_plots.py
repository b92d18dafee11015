"""Figures of the sensitivity attribution (:mod:`analysis.sensitivity`): COT ECDFs per terrain,
the formulation ladder, the Morris indices."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.common import terrain_label, terrain_order  # noqa: E402
from analysis.sensitivity_stats import (COT_LOW, REFERENCE, _cot, _rejected,  # noqa: E402
                                        family, rejected_cot)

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
            c = rejected_cot(_rejected(sel))
            if len(c) >= 3:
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
