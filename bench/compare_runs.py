"""Two stored sweeps of the same study, compared on the seeds both have solved.

    python bench/compare_runs.py runs/table2-v1 runs/table2 [--out docs/bench/F.json]

For every terrain in both runs: the seeds both have solved, the verified count of each on
those seeds, the seeds verified by one run only, best and median verified COT, the distinct
gaits (``analysis.optima``), the W1 distance of the verified COTs (relative to A's median),
median wall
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
from scipy.stats import wasserstein_distance

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

sys.path.insert(0, str(ROOT / "bench"))

from analysis.optima import gait_counts  # noqa: E402
from convergence import summarize  # noqa: E402
from pipeline.store import load_records, verified_mask  # noqa: E402


def _times(df: pd.DataFrame):
    """Start and end of every solve, as UTC timestamps (NaT where unknown)."""
    return (pd.to_datetime(df["started_at"], utc=True, errors="coerce"),
            pd.to_datetime(df["finished_at"], utc=True, errors="coerce"))


def terrain_wall_s(df: pd.DataFrame) -> float:
    """Seconds from the first solve's start to the last solve's end (NaN if unknown)."""
    start, end = _times(df)
    return float((end.max() - start.min()).total_seconds()) if end.notna().any() else float("nan")


def straggler_tail_s(df: pd.DataFrame) -> float:
    """Seconds between the first and the last worker finishing its last solve of a terrain
    (the time a core sat idle at the end; NaN with one worker)."""
    last = _times(df)[1].groupby(df["worker_pid"]).max()
    return float((last.max() - last.min()).total_seconds()) if len(last) > 1 else float("nan")


def summary(df: pd.DataFrame) -> dict:
    """:func:`convergence.summarize` of stored records, with the count of each IPOPT status."""
    out = summarize(df.to_dict("records"))
    out["statuses"] = {str(k): int(v) for k, v in df["status"].value_counts().items()}
    if "polish_status" in df:  # the polish of issue 12: kept, and stopped at its iteration cap
        out["polished"] = int((df["polish_status"] == "polished").sum())
        out["polish_at_cap"] = int(df["polish_status"].str.contains("Maximum_Iterations").sum())
    return out


def within_spread(a: pd.DataFrame, b: pd.DataFrame, rtol: float = 1e-7) -> int:
    """Seeds (verified in both) whose B COT lies in the range of A's polished COTs over
    A's seeds of the same first-stage COT (to ``rtol``): the spread A's own polish shows
    across equivalent starts, widened by 1e-4."""
    both = verified_mask(a).to_numpy() & verified_mask(b).to_numpy()
    s1 = a["stage1_cot"].to_numpy()
    n = 0
    for i in np.flatnonzero(both):
        same = verified_mask(a).to_numpy() & (np.abs(s1 - s1[i]) <= rtol * abs(s1[i]))
        lo, hi = a["cot"][same].min(), a["cot"][same].max()
        n += bool(lo * (1 - 1e-4) <= b["cot"].iloc[i] <= hi * (1 + 1e-4))
    return n


def _gaits(df: pd.DataFrame) -> int:
    """Distinct verified gaits (analysis.optima's tolerances)."""
    counts = gait_counts(df)
    return int(counts["n_distinct_gaits"].iloc[0]) if len(counts) else 0


def compare(run_a: str, run_b: str) -> dict:
    a, b = load_records(run_a), load_records(run_b)
    out = {"run_a": run_a, "run_b": run_b, "terrains": {}}
    for terrain in [t for t in a["terrain"].unique() if t in set(b["terrain"])]:
        ta, tb = a[a["terrain"] == terrain], b[b["terrain"] == terrain]
        common = set(ta["seed"]) & set(tb["seed"])
        ca = ta[ta["seed"].isin(common)].sort_values("seed").reset_index(drop=True)
        cb = tb[tb["seed"].isin(common)].sort_values("seed").reset_index(drop=True)
        va, vb = verified_mask(ca).to_numpy(), verified_mask(cb).to_numpy()
        cot_a, cot_b = ca["cot"][va].to_numpy(), cb["cot"][vb].to_numpy()
        out["terrains"][terrain] = {
            "median_cot_a": float(np.median(cot_a)) if len(cot_a) else float("nan"),
            "median_cot_b": float(np.median(cot_b)) if len(cot_b) else float("nan"),
            "distinct_gaits_a": _gaits(ca), "distinct_gaits_b": _gaits(cb),
            "verified_both": int((va & vb).sum()), "within_spread": within_spread(ca, cb),
            # the COT distributions' W1 distance, relative to A's median (scale-free)
            "w1_rel": float(wasserstein_distance(cot_a, cot_b) / np.median(cot_a))
            if len(cot_a) and len(cot_b) else float("nan"),
            "common_seeds": len(common),
            "a": summary(ca), "b": summary(cb),
            "verified_by_a_only": int((va & ~vb).sum()),
            "verified_by_b_only": int((vb & ~va).sum()),
            "a_terrain_wall_s": terrain_wall_s(ta),
            "b_terrain_wall_s": terrain_wall_s(tb),
            "a_solved_total": int(len(ta)), "b_solved_total": int(len(tb)),
            "b_straggler_tail_s": straggler_tail_s(tb),
        }
    return out


def _polish_line(sa: dict, sb: dict) -> str:
    """`` polished A->B, at cap A->B, median COT A->B`` where both runs have a polish."""
    if "polished" not in sa or "polished" not in sb:
        return ""
    return (f"  polished {sa['polished']}->{sb['polished']}, at cap {sa['polish_at_cap']}->"
            f"{sb['polish_at_cap']}, median COT {sa['median_cot']:.4f}->{sb['median_cot']:.4f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a")
    ap.add_argument("run_b")
    ap.add_argument("--out", default=None, help="write the comparison as JSON here")
    args = ap.parse_args(argv)
    res = compare(args.run_a, args.run_b)
    print(f"A = {args.run_a}   B = {args.run_b}   (seeds both solved)")
    head = (f"{'terrain':15s}{'seeds':>6s}{'ver A':>7s}{'ver B':>7s}{'A only':>7s}{'B only':>7s}"
            f"{'best A':>8s}{'best B':>8s}{'med A':>8s}{'med B':>8s}{'gaits':>7s}{'W1/med':>8s}"
            f"{'wall A':>8s}{'wall B':>8s}{'it A':>6s}{'it B':>6s}")
    print(head)
    for terrain, r in res["terrains"].items():
        sa, sb = r["a"], r["b"]
        print(f"{terrain:15s}{r['common_seeds']:6d}{sa['verified']:7d}{sb['verified']:7d}"
              f"{r['verified_by_a_only']:7d}{r['verified_by_b_only']:7d}"
              f"{sa['best_cot']:8.4f}{sb['best_cot']:8.4f}{r['median_cot_a']:8.4f}"
              f"{r['median_cot_b']:8.4f}{r['distinct_gaits_a']:>4d}/{r['distinct_gaits_b']:<2d}"
              f"{100 * r['w1_rel']:7.2f}%{r['within_spread']:>5d}/{r['verified_both']:<4d}"
              f"{sa['median_wall_s']:7.1f}s"
              f"{sb['median_wall_s']:7.1f}s{sa['median_iterations']:6.0f}"
              f"{sb['median_iterations']:6.0f}"
              + _polish_line(sa, sb))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(res, indent=1, default=str))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
