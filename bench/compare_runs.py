"""Two stored sweeps of the same study, compared on the seeds both have solved.

    python bench/compare_runs.py runs/table2-v1 runs/table2 [--out docs/bench/F.json]

For every terrain in both runs: the seeds both have solved, the verified count of each on
those seeds, the seeds verified by one run only, best and median verified COT, median wall
time and iterations per solve, and the wall time of the terrain (first start to last end of
its solves, from the stored ``started_at``/``finished_at``). Reads only stored records (the
same seeds give the same random guesses: ``guess_seed(base_seed, terrain, replicate)``), so
it measures what a change of solver settings did to the study's own results.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.store import load_records, verified_mask  # noqa: E402


def terrain_wall_s(df: pd.DataFrame) -> float:
    """Seconds from the first solve's start to the last solve's end (NaN if unknown)."""
    start = pd.to_datetime(df["started_at"], utc=True, errors="coerce")
    end = pd.to_datetime(df["finished_at"], utc=True, errors="coerce")
    if start.isna().all() or end.isna().all():
        return float("nan")
    return float((end.max() - start.min()).total_seconds())


def straggler_tail_s(df: pd.DataFrame) -> float:
    """Seconds between the first and the last worker finishing its last solve of a terrain
    (the time a core sat idle at the end; NaN with one worker)."""
    end = pd.to_datetime(df["finished_at"], utc=True, errors="coerce")
    last = end.groupby(df["worker_pid"]).max()
    return float((last.max() - last.min()).total_seconds()) if len(last) > 1 else float("nan")


def summary(df: pd.DataFrame) -> dict:
    ok = verified_mask(df)
    cots = df.loc[ok, "cot"]
    return {
        "solved": int(len(df)),
        "verified": int(ok.sum()),
        "verified_rate": float(ok.mean()) if len(df) else float("nan"),
        "best_cot": float(cots.min()) if len(cots) else float("nan"),
        "median_cot": float(cots.median()) if len(cots) else float("nan"),
        "median_wall_s": float(df["wall_s"].median()),
        "median_wall_s_verified": float(df.loc[ok, "wall_s"].median()) if ok.any() else float("nan"),
        "median_iterations": float(df["iterations"].median()),
        "ms_per_iteration": float(1000 * df["wall_s"].sum() / max(df["iterations"].sum(), 1)),
        "statuses": {str(k): int(v) for k, v in df["status"].value_counts().items()},
    }


def compare(run_a: str, run_b: str) -> dict:
    a, b = load_records(run_a), load_records(run_b)
    out = {"run_a": run_a, "run_b": run_b, "terrains": {}}
    for terrain in [t for t in a["terrain"].unique() if t in set(b["terrain"])]:
        ta = a[a["terrain"] == terrain].set_index("seed")
        tb = b[b["terrain"] == terrain].set_index("seed")
        common = sorted(set(ta.index) & set(tb.index))
        ca, cb = ta.loc[common].reset_index(), tb.loc[common].reset_index()
        va, vb = verified_mask(ca).to_numpy(), verified_mask(cb).to_numpy()
        out["terrains"][terrain] = {
            "common_seeds": len(common),
            "a": summary(ca), "b": summary(cb),
            "verified_by_a_only": int((va & ~vb).sum()),
            "verified_by_b_only": int((vb & ~va).sum()),
            "a_terrain_wall_s": terrain_wall_s(ta.reset_index()),
            "b_terrain_wall_s": terrain_wall_s(tb.reset_index()),
            "a_solved_total": int(len(ta)), "b_solved_total": int(len(tb)),
            "b_straggler_tail_s": straggler_tail_s(tb.reset_index()),
        }
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a")
    ap.add_argument("run_b")
    ap.add_argument("--out", default=None, help="write the comparison as JSON here")
    args = ap.parse_args(argv)
    res = compare(args.run_a, args.run_b)
    print(f"A = {args.run_a}   B = {args.run_b}   (seeds both solved)")
    head = (f"{'terrain':15s}{'seeds':>6s}{'ver A':>7s}{'ver B':>7s}{'A only':>7s}{'B only':>7s}"
            f"{'best A':>8s}{'best B':>8s}{'wall A':>8s}{'wall B':>8s}{'it A':>6s}{'it B':>6s}")
    print(head)
    for terrain, r in res["terrains"].items():
        sa, sb = r["a"], r["b"]
        print(f"{terrain:15s}{r['common_seeds']:6d}{sa['verified']:7d}{sb['verified']:7d}"
              f"{r['verified_by_a_only']:7d}{r['verified_by_b_only']:7d}"
              f"{sa['best_cot']:8.4f}{sb['best_cot']:8.4f}{sa['median_wall_s']:7.1f}s"
              f"{sb['median_wall_s']:7.1f}s{sa['median_iterations']:6.0f}{sb['median_iterations']:6.0f}")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(res, indent=1, default=lambda v: None
                                             if isinstance(v, float) and np.isnan(v) else str(v)))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
