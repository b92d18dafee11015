"""MuJoCo validations of a run: table, simulated-vs-optimized portraits (Fig. 9), walk GIF.

    python analysis/validation.py --run runs/validation [--out runs/validation/report]

Reads only what ``python -m pipeline.validate`` stored beside the run
(``validation/`` records and ``validation_series/`` time series). Writes

- ``validation.md`` / ``validation.csv``: per validated gait (every validation stored) the steps walked, tracking
  RMS per joint, contact sequence agreement, COT simulated vs optimized, collocation error;
- ``sim_portraits.png`` / ``.pdf`` (one row per terrain: the validation of its best
  verified gait): Fig. 9's phase portraits, the simulated ("actual")
  against the optimized ("desired") joint trajectories in step labels (stance/swing);
- ``sim_walk_<terrain>_seed<k>.gif``: the simulated walk drawn with our stick-figure renderer
  (the MuJoCo-rendered GIF, when offscreen GL was available, is in ``validation/``).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.animation import PillowWriter  # noqa: E402

from analysis.common import markdown_table, terrain_label, terrain_order  # noqa: E402
from analysis.drawing import draw_ground, draw_stick_figure  # noqa: E402
from pipeline.npmodel import NumpyModel  # noqa: E402
from pipeline.robot import build_geometry  # noqa: E402
from pipeline.store import (load_records, load_robustness, load_validation,  # noqa: E402
                            load_validation_series, record_config)
from pipeline.mjcf import simulated_height  # noqa: E402

JOINTS = ("hip", "knee", "ankle")
LEG_WORDS = {"A": "stance", "B": "non-stance"}


def validation_table(val: pd.DataFrame) -> pd.DataFrame:
    """One row per validated gait, the columns a reader needs first."""
    if val.empty:
        return pd.DataFrame()
    rows = []
    for _, r in val.iterrows():
        row = {"terrain": r["terrain"], "seed": int(r["seed"]),
               "steps": f"{int(r['steps_completed'])}/{int(r['steps_requested'])}",
               "fell": r["fall_reason"] if bool(r["fell"]) else "",
               "COT sim": round(float(r["cot_sim"]), 4), "COT opt": round(float(r["cot_opt"]), 4),
               "sequence as scheduled": f"{float(r['sequence_match_rate']):.0%}"}
        for leg in ("A", "B"):
            for j in JOINTS:
                col = f"rms_{j}_{leg}"
                if col in r:
                    row[f"RMS {j} {LEG_WORDS[leg]} (rad)"] = round(float(r[col]), 4)
        row["HS local error q"] = f"{float(r['local_max_q']):.1e}"
        rows.append(row)
    order = {t: i for i, t in enumerate(terrain_order(val["terrain"].unique()))}
    return pd.DataFrame(rows).sort_values("terrain", key=lambda s: s.map(order))


def robustness_table(val: pd.DataFrame, rob: pd.DataFrame) -> pd.DataFrame:
    """Steps walked per gait (rows) and perturbation (columns), the nominal walk first."""
    if rob.empty:
        return pd.DataFrame()
    walked = lambda r: f"{int(r['steps_completed'])}/{int(r['steps_requested'])}"  # noqa: E731
    rows = []
    for (terrain, seed), group in rob.groupby(["terrain", "seed"], sort=False):
        row = {"terrain": terrain, "seed": int(seed)}
        nominal = val[(val["terrain"] == terrain) & (val["seed"] == seed)] if not val.empty \
            else val
        row["nominal"] = walked(nominal.iloc[0]) if not nominal.empty else ""
        row.update({r["perturbation"]: walked(r) for _, r in group.iterrows()})
        rows.append(row)
    order = {t: i for i, t in enumerate(terrain_order(rob["terrain"].unique()))}
    # a perturbation not simulated on a terrain (a slope error on stairs): "–"
    return pd.DataFrame(rows).fillna("–").sort_values("terrain", key=lambda s: s.map(order))


def validation_folders(run_dir) -> List[Path]:
    """The run folder and those of its variants (``<run>/<variant>/``) that hold validations."""
    run_dir = Path(run_dir)
    subs = sorted(p for p in run_dir.iterdir() if p.is_dir() and (p / "validation").is_dir()) \
        if run_dir.is_dir() else []
    return ([run_dir] if (run_dir / "validation").is_dir() else []) + subs


def _gather(folders: Sequence[Path], load) -> pd.DataFrame:
    """``load(folder)`` of every folder, concatenated, with its folder in column ``run``."""
    frames = [load(f).assign(run=str(f)) for f in folders]
    frames = [f for f in frames if len(f)]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def primary_validations(val: pd.DataFrame, records: pd.DataFrame) -> pd.DataFrame:
    """One validation per terrain: that of the terrain's best verified solve if it was
    validated (what ``make validate`` does), else the one that walked the most steps."""
    from analysis.common import best_solves

    best = best_solves(records)
    rows = []
    for terrain, group in val.groupby("terrain", sort=False):
        pick = group[group["seed"] == best.loc[terrain, "seed"]] if terrain in best.index \
            else group.iloc[0:0]
        if pick.empty:
            pick = group.sort_values(["steps_completed", "seed"], ascending=[False, True])
        rows.append(pick.iloc[0])
    return pd.DataFrame(rows).reset_index(drop=True)


def _by_step(s: pd.DataFrame, xcol: str, ycol: str):
    """x, y with a gap (NaN) at every step change, so the relabelling draws no line."""
    x, y = s[xcol].to_numpy(dtype=float), s[ycol].to_numpy(dtype=float)
    cut = np.flatnonzero(np.diff(s["step"].to_numpy()) != 0) + 1
    return np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)


def plot_sim_portraits(run_dir, out_dir, val: pd.DataFrame, dpi: int = 150) -> List[Path]:
    """Fig. 9: q vs qdot of hip, knee, ankle (stance and non-stance), simulated vs desired."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    terrains = terrain_order(val["terrain"].unique())
    fig, axes = plt.subplots(len(terrains), 3, figsize=(11, 3.3 * len(terrains)), squeeze=False,
                             constrained_layout=True)
    for row, terrain in enumerate(terrains):
        r = val[val["terrain"] == terrain].iloc[0]
        s = load_validation_series(r.get("run", run_dir), terrain, int(r["seed"]))
        done = s["step"] < int(r["steps_completed"])
        s = s[done] if done.any() else s
        for col, j in enumerate(JOINTS):
            ax = axes[row, col]
            for leg, colour in (("A", "tab:blue"), ("B", "tab:orange")):
                name = f"{j}_{leg}"
                ax.plot(*_by_step(s, f"q_lab_{name}", f"dq_lab_{name}"), color=colour, lw=0.6,
                        alpha=0.55, label=f"{LEG_WORDS[leg]}, simulated")
                ax.plot(*_by_step(s, f"q_ref_{name}", f"dq_ref_{name}"), color="k", lw=1.0,
                        ls="--" if leg == "A" else ":", label=f"{LEG_WORDS[leg]}, optimized")
            ax.set_xlabel(f"{j} angle (rad)")
            ax.set_ylabel(f"{j} velocity (rad/s)")
            ax.grid(alpha=0.3)
            if col == 0:
                ax.set_title(f"{terrain_label(terrain)}: {int(r['steps_completed'])} steps in "
                             "MuJoCo", loc="left", fontsize=10)
        axes[row, 2].legend(fontsize=7, loc="best")
    paths = []
    for ext in ("png", "pdf"):
        p = out_dir / f"sim_portraits.{ext}"
        fig.savefig(p, dpi=dpi)
        paths.append(p)
    plt.close(fig)
    return paths


def sim_walk_gif(run_dir, out_dir, record: pd.Series, solve_record: pd.Series, steps: int = 4,
                 fps: float = 20.0) -> Path:
    """The simulated walk of one validation as a stick-figure GIF (physical legs coloured)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    terrain = str(record["terrain"])
    cfg = record_config(solve_record)
    geom = build_geometry(cfg.robot)
    nm = NumpyModel(geom)
    s = load_validation_series(record.get("run", run_dir), terrain, int(record["seed"]))
    s = s[s["step"] < steps]
    q = s[[f"q_{n}" for n in geom.coord_names]].to_numpy()
    t = s["t"].to_numpy()
    picks = np.searchsorted(t, np.arange(t[0], t[-1], 1.0 / fps))
    fig, ax = plt.subplots(figsize=(7, 3.2), constrained_layout=True)
    x_lo, x_hi = q[:, 0].min() - 0.5, q[:, 0].max() + 0.5
    xs = np.linspace(x_lo, x_hi, 800)
    g = simulated_height(cfg.terrain, xs)  # the MJCF's staircase, beyond eq. 17's treads
    path = out_dir / f"sim_walk_{terrain}_seed{int(record['seed'])}.gif"
    writer = PillowWriter(fps=fps)
    contact_cols = [f"contact_{c.name}" for c in geom.contacts]
    with writer.saving(fig, str(path), dpi=90):
        for k in picks:
            ax.clear()
            draw_ground(ax, xs, g, g.min() - 0.1)
            pts = nm.points(q[k])
            loaded = [c.name for c, col in zip(geom.contacts, contact_cols) if bool(s[col].iloc[k])]
            draw_stick_figure(ax, pts, com=nm.com(q[k], np.zeros(geom.nq))[0], loaded=loaded)
            ax.set_xlim(q[k, 0] - 1.0, q[k, 0] + 1.0)
            ax.set_ylim(g.min() - 0.1, q[:, 1].max() + 0.9)
            ax.set_aspect("equal")
            ax.set_title(f"{terrain_label(terrain)}, MuJoCo: t = {t[k]:.2f} s, step "
                         f"{int(s['step'].iloc[k]) + 1}", fontsize=9)
            writer.grab_frame()
    plt.close(fig)
    return path


def write_validation_report(run_dir, out_dir) -> Dict[str, Path]:
    """Everything of this module for one run (with its variants' folders, e.g. those of
    ``experiment=validation``); {} if none holds a validation.

    Keys: ``validation_md``, ``validation_csv``, ``sim_portraits_png``, ``sim_portraits_pdf``,
    ``sim_walk_<terrain>`` (one GIF per validated terrain) and, if the run holds perturbed
    walks (``robustness=true``), ``robustness_md``.
    """
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    folders = validation_folders(run_dir)
    val = _gather(folders, load_validation)
    if val.empty:
        return {}
    out_dir.mkdir(parents=True, exist_ok=True)
    table = validation_table(val)
    files: Dict[str, Path] = {"validation_md": out_dir / "validation.md",
                              "validation_csv": out_dir / "validation.csv"}
    files["validation_md"].write_text(
        "# MuJoCo validation\n\n" + markdown_table(table) + "\n\nObserved contact sequences "
        "(first steps):\n\n" + "\n".join(
            f"- {r['terrain']} seed {int(r['seed'])}: scheduled `{r['scheduled_sequence']}`; "
            "observed " + "; ".join(f"`{o}`" for o in json.loads(r["observed_sequences"])[:4])
            for _, r in val.iterrows()) + "\n")
    table.to_csv(files["validation_csv"], index=False)
    robust = robustness_table(val, _gather(folders, load_robustness))
    if not robust.empty:
        files["robustness_md"] = out_dir / "robustness.md"
        files["robustness_md"].write_text(
            "# Robustness in MuJoCo\n\nSteps walked of those requested, one perturbation "
            "at a time (pipeline/robustness.py):\n\n" + markdown_table(robust) + "\n")
    records = _gather(folders, load_records)
    primary = primary_validations(val, records)
    png, pdf = plot_sim_portraits(run_dir, out_dir, primary)
    files.update({"sim_portraits_png": png, "sim_portraits_pdf": pdf})
    for _, r in primary.iterrows():
        solve = records[(records["terrain"] == r["terrain"]) & (records["seed"] == r["seed"])]
        if not solve.empty:
            files[f"sim_walk_{r['terrain']}"] = sim_walk_gif(run_dir, out_dir, r, solve.iloc[0])
    return files


def main(argv: Optional[Sequence[str]] = None) -> int:
    from analysis.common import run_parser

    ap = run_parser(__doc__, default_out="report", seeds=False)
    args = ap.parse_args(argv)
    run_dir = Path(args.run)
    out = Path(args.out) if args.out else run_dir / "report"
    files = write_validation_report(run_dir, out)
    if not files:
        print(f"{run_dir}: no validation stored (run python -m pipeline.validate first)",
              file=sys.stderr)
        return 1
    for p in files.values():
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
