"""Issue 12's targets on a stored polished run: is its COT physics or an artefact of knobs?

    python bench/fidelity.py --run runs/fidelity [--out docs/bench/fidelity.json]

Per terrain, from the stored records only: the verified rate, how the polish ended
(``polish_status``), best and median COT of the verified solves against stage 1's, the
regulariser's share of the objective (median and max), the worst disagreement between the
objective's COT and the COT integrated on the interpolants, the energy audit's share of the
step's work (``res_energy_share``), the mesh of the stored trajectories, iterations and wall
time (median: stage 1 and polish), and the bounds active at every verified solve. Prints a
table and writes JSON, with issue 12's targets as booleans: verified >= 95 % (flat) or
>= 90 % (other terrains), median regulariser share <= 2 %, objective and integrated COT
within 1 % on every verified solve.
"""
from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from typing import Dict

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from benchjson import write_json  # noqa: E402
from pipeline.store import load_records, verified_mask  # noqa: E402

TARGET_RATE = {"flat": 0.95}  # issue 12; every other terrain 0.90
TARGET_REG_SHARE, TARGET_COT_AGREEMENT = 0.02, 0.01


def _median(s: pd.Series) -> float:
    return float(s.median()) if len(s) else float("nan")


def terrain_summary(terrain: str, g: pd.DataFrame) -> Dict:
    """One terrain's row of the JSON (``g``: its stored records)."""
    v = g[verified_mask(g)]
    gap = ((v["cot"] - v["cot_integrated"]).abs() / v["cot_integrated"].abs())
    energy = v.get("res_energy_share", pd.Series(dtype=float))
    active = collections.Counter(label for text in v["active_bounds"].dropna()
                                 for label in json.loads(text))
    rate = len(v) / len(g) if len(g) else 0.0
    row = {"terrain": terrain, "solves": len(g), "verified": len(v), "verified_rate": rate,
           "polish_status": dict(collections.Counter(g["polish_status"].fillna(""))),
           "best_cot": float(v["cot"].min()) if len(v) else float("nan"),
           "median_cot": _median(v["cot"]), "median_stage1_cot": _median(g["stage1_cot"]),
           "median_reg_share": _median(v["reg_share"]),
           "max_reg_share": float(v["reg_share"].max()) if len(v) else float("nan"),
           "max_cot_gap": float(gap.max()) if len(v) else float("nan"),
           "median_energy_share": _median(energy),
           "max_energy_share": float(energy.max()) if len(energy) else float("nan"),
           "trajectory_nodes": dict(collections.Counter(
               g.get("trajectory_nodes", pd.Series(dtype=str)).fillna("unknown"))),
           "median_iterations": {k: _median(g[f"{k}_iterations"]) for k in ("stage1", "polish")},
           "median_wall_s": {"total": _median(g["wall_s"]), "stage1": _median(g["stage1_wall_s"]),
                             "polish": _median(g["polish_wall_s"])},
           "active_at_every_verified": sorted(k for k, n in active.items() if n == len(v)),
           "active_counts": dict(active.most_common())}
    row["targets"] = {
        "verified_rate": rate >= TARGET_RATE.get(terrain, 0.90),
        "median_reg_share": row["median_reg_share"] <= TARGET_REG_SHARE,
        "cot_agreement": row["max_cot_gap"] <= TARGET_COT_AGREEMENT}
    return row


def _table(rows) -> str:
    head = (f"{'terrain':12s} {'verified':>9s} {'best COT':>9s} {'median':>8s} {'stage 1':>8s} "
            f"{'reg med':>8s} {'gap max':>8s} {'energy':>8s} {'wall s':>7s} {'targets':>8s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        ok = sum(r["targets"].values())
        lines.append(f"{r['terrain']:12s} {r['verified']:4d}/{r['solves']:<4d} "
                     f"{r['best_cot']:9.5f} {r['median_cot']:8.5f} "
                     f"{r['median_stage1_cot']:8.5f} {r['median_reg_share']:8.2%} "
                     f"{r['max_cot_gap']:8.2%} {r['median_energy_share']:8.3%} "
                     f"{r['median_wall_s']['total']:7.1f} {ok:>5d}/{len(r['targets'])}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", required=True, help="a stored run folder (a method with a polish stage)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "fidelity.json"))
    args = ap.parse_args(argv)
    records = load_records(args.run)
    if records.empty:
        print(f"{args.run}: no stored records", file=sys.stderr)
        return 2
    rows = [terrain_summary(t, g) for t, g in records.groupby("terrain", sort=True)]
    print(_table(rows))
    write_json(args.out, {"run": str(args.run), "rows": rows, "git_commit": sorted(
        records["git_commit"].dropna().unique().tolist())})
    return 0


if __name__ == "__main__":
    sys.exit(main())
