"""Sweep throughput: the same seeds with 1 and 2 workers, in one run.

    python bench/throughput.py --seeds 8 [Hydra overrides, e.g. nodes=[11,11,11,5]]

Runs the real runner (``pipeline.run.run``) twice into a temporary folder and prints the
speed-up of 2 workers over 1 and the share of worker time spent building problems, also
extrapolated to a 200-seed sweep; writes docs/bench/throughput.json.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "throughput.json"))
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    from pipeline.compose import compose
    from pipeline.run import run
    from pipeline.store import load_records

    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for jobs in (1, 2):
            cfg = compose([f"terrain={args.terrain}", f"sweep.seeds={args.seeds}",
                           f"sweep.n_jobs={jobs}", f"sweep.name=jobs{jobs}", f"paths.runs={tmp}",
                           *args.overrides])
            t0 = time.perf_counter()
            run(cfg, progress=False)
            wall = time.perf_counter() - t0
            recs = load_records(Path(tmp) / f"jobs{jobs}")
            builds = recs["build_s"].sum()  # nonzero once per worker
            solves = recs["wall_s"].sum()
            median = float(statistics.median(recs["wall_s"]))
            results[jobs] = {
                "wall_s": wall, "solve_s_total": float(solves), "build_s_total": float(builds),
                "median_solve_s": median, "verified": int(recs["verified"].sum()),
                "build_share": float(builds / (jobs * wall)),
                "build_share_200_seeds": float(builds / (builds + 200 * median)),
                "statuses": recs["status"].value_counts().to_dict()}
    speedup = results[1]["wall_s"] / results[2]["wall_s"]
    same = results[1]["verified"] == results[2]["verified"]
    print(f"{'workers':>8} {'wall s':>8} {'median solve s':>15} {'verified':>9} "
          f"{'build share':>12} {'build share (200 seeds)':>24}")
    for jobs, r in results.items():
        print(f"{jobs:8d} {r['wall_s']:8.1f} {r['median_solve_s']:15.1f} {r['verified']:9d} "
              f"{r['build_share']:12.1%} {r['build_share_200_seeds']:24.2%}")
    print(f"speed-up of 2 workers over 1: {speedup:.2f}x (same verified count: {same})")
    out = {"seeds": args.seeds, "terrain": args.terrain, "overrides": args.overrides,
           "speedup": speedup, "workers": results,
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform()}}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
