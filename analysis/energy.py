"""Energy budget per step: where a gait's potential energy goes, and what the actuators do.

    python -m analysis.energy --run runs/table2      # prints the table, writes energy.md/csv

Over one periodic step the energy balance (verified per solve by ``check_energy``) reads

    m g Δh_drop = E_impact − W_net,

with Δh_drop the height the robot descends per step (d tan(−α) on a ramp of slope α, d the
horizontal step length; −h on stairs of height h; 0 on flat ground), E_impact the kinetic
energy the plastic impacts remove (``impact_loss``) and W_net the actuators' net work
(Σ ``work_domain<n>``). The COT counts the actuators' absolute work only,
W_abs = COT · m g d, so energy that the impacts dissipate is free in the objective. The table
shows per terrain the best gait's budget and the medians over the verified gaits, and the
impact share of the drop on descending terrain. Only stored records are read.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np
import pandas as pd

from analysis.common import (best_solves, load_run, markdown_table, run_parser, terrain_order,
                             verified_mask)
from pipeline.robot import build_geometry
from pipeline.store import record_config

#: Columns of :func:`energy_budget`.
BUDGET_COLUMNS = ("terrain", "seed", "cot", "drop_m", "potential_J", "impact_J", "net_work_J",
                  "abs_work_J", "impact_share", "closure_J")


def _terrain_and_weight(record: pd.Series) -> tuple:
    """(slope in rad, stair height in m, m g in N) of one stored solve, from its config."""
    cfg = record_config(record)
    return cfg.terrain.slope, cfg.terrain.stair_height, float(build_geometry(cfg.robot).weight)


def drop_per_step(slope: float, stair_height: float, step_length: float) -> float:
    """Height descended per step (m; negative uphill): −h on stairs, d tan(−α) on a ramp."""
    if stair_height:
        return -stair_height
    return -step_length * math.tan(slope) + 0.0  # + 0.0: no "-0.000" on flat ground


def energy_budget(records: pd.DataFrame) -> pd.DataFrame:
    """The energy budget of one step of every verified solve.

    Returns
    -------
    pandas.DataFrame
        One row per verified solve (:data:`BUDGET_COLUMNS`): ``drop_m`` (m, positive
        downhill), ``potential_J`` = m g drop, ``impact_J``, ``net_work_J`` (Σ domain work),
        ``abs_work_J`` = COT · m g d (J), ``impact_share`` = impact_J / potential_J where
        the step descends (NaN otherwise) and ``closure_J`` = potential_J − impact_J +
        net_work_J, the balance's residual (≈ 0 for a gait that verifies). Empty for
        records without ``impact_loss`` or ``step_length`` (older runs).
    """
    if records.empty or not {"impact_loss", "step_length", "cot"} <= set(records.columns):
        return pd.DataFrame(columns=list(BUDGET_COLUMNS))  # older runs: no budget stored
    ok = records[verified_mask(records)]
    key = ok["config_hash"] if "config_hash" in ok else ok["terrain"]
    first = ~key.duplicated().to_numpy()  # one config per hash: read it once
    per_config = {k: _terrain_and_weight(ok.loc[i])
                  for k, i in zip(key[first], ok.index[first])}
    rows = []
    for k, (_, r) in zip(key, ok.iterrows()):
        slope, stair, mg = per_config[k]
        drop = drop_per_step(slope, stair, float(r["step_length"]))
        work = float(sum(r[f"work_domain{n}"] for n in range(1, 5)
                         if f"work_domain{n}" in r and np.isfinite(r[f"work_domain{n}"])))
        pot, imp = mg * drop, float(r["impact_loss"])
        rows.append((r["terrain"], int(r["seed"]), float(r["cot"]), drop, pot, imp, work,
                     float(r["cot"]) * mg * float(r["step_length"]),
                     imp / pot if pot > 1e-9 else np.nan, pot - imp + work))
    return pd.DataFrame(rows, columns=list(BUDGET_COLUMNS))


def budget_table(records: pd.DataFrame, budget: Optional[pd.DataFrame] = None) -> pd.DataFrame:
    """Per terrain: the best gait's budget and the medians over its verified gaits
    (``budget``: :func:`energy_budget` of ``records``, computed here if not given)."""
    budget = energy_budget(records) if budget is None else budget
    best = best_solves(records)
    out = []
    for terrain in terrain_order(budget["terrain"]) if len(budget) else []:
        mine = budget[budget["terrain"] == terrain]
        top = mine[mine["seed"] == int(best.loc[terrain, "seed"])].iloc[0]
        out.append({"terrain": terrain, "verified": len(mine), "best seed": int(top["seed"]),
                    "COT": f"{top['cot']:.4f}", "drop per step m": f"{top['drop_m']:.3f}",
                    "m g drop J": f"{top['potential_J']:.2f}",
                    "impacts J": f"{top['impact_J']:.2f}",
                    "actuators net J": f"{top['net_work_J']:.2f}",
                    "actuators abs J": f"{top['abs_work_J']:.2f}",
                    "impact share of drop": _pct(top["impact_share"]),
                    "median impact share": _pct(mine["impact_share"].median()),
                    "max closure J": f"{mine['closure_J'].abs().max():.3f}"})
    return pd.DataFrame(out)


def _pct(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{100 * x:.0f} %"


def to_markdown(table: pd.DataFrame) -> str:
    """The budget table with what its columns mean."""
    head = ("# Energy budget per step\n\nPer terrain, the best verified gait's step: the "
            "potential energy it descends (m g drop), the kinetic energy its impacts remove, "
            "the actuators' net and absolute work (COT · m g d); the impact share of the drop "
            "for that gait and the median over the verified gaits; the largest residual of "
            "m g drop = impacts − net work over the verified gaits. The COT counts the "
            "absolute work only: what the impacts dissipate is free.\n\n")
    return head + (markdown_table(table) if len(table) else "No verified solve.") + "\n"


def write_energy(records: pd.DataFrame, out_dir) -> Dict[str, Path]:
    """Write ``energy.md`` and ``energy.csv`` (every verified solve's budget)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "energy.md", "csv": out / "energy.csv"}
    budget = energy_budget(records)  # once: it reads each configuration
    paths["md"].write_text(to_markdown(budget_table(records, budget)), encoding="utf-8")
    budget.to_csv(paths["csv"], index=False)
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.energy --run runs/<sweep> [--out <dir>] [--seeds N]``."""
    args = run_parser(__doc__, "analysis", raw=True).parse_args(argv)
    records = load_run(args.run, args.seeds)
    if records is None:
        return 2
    paths = write_energy(records, args.out or args.run / "analysis")
    print(paths["md"].read_text(encoding="utf-8"))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
