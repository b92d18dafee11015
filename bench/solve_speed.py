"""Per-solve speed: the straightforward build against the optimized build, same seeds, one run.

    python bench/solve_speed.py [--terrain flat] [--seeds 8] [extra Hydra overrides]

The two builds run side by side, one process (one core) each, so that both see the same
machine load; each process builds its problem and solver once and solves the seeds in
order. ``--baseline`` and ``--optimized`` are Hydra overrides (quoted, space separated):

- baseline: ``BASELINE`` below -- one MX
  graph, no ``expand``, no mapping, no compiled code, every row handed to IPOPT, IPOPT's
  default initial barrier parameter, IPOPT's default line search (no early restoration),
  glibc's default malloc behaviour;
- optimized: the defaults (one SX graph, free rows dropped, mu_init 1e-3,
  expect_infeasible_problem, freed memory kept; see conf/solver/ipopt_mumps.yaml).

Prints both summaries and their ratios and writes docs/bench/solve-speed.json with keys
``baseline`` and ``optimized`` (each: median_wall_s, ms_per_iteration, eval_share,
verified_rate, median_iterations, ... and one row per seed) and ``ratios``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from convergence import _worker, summarize  # noqa: E402

BASELINE = ("solver.build=mx solver.drop_free_rows=false solver.mu_init=0.1 "
            "solver.expect_infeasible_problem=false solver.keep_freed_memory=false")
OPTIMIZED = ""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--baseline", default=BASELINE)
    ap.add_argument("--optimized", default=OPTIMIZED)
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "solve-speed.json"))
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for both builds")
    args = ap.parse_args(argv)
    from joblib import Parallel, delayed

    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    common = [f"terrain={args.terrain}", *args.overrides]
    builds = {"baseline": common + args.baseline.split(),
              "optimized": common + args.optimized.split()}
    t0 = time.perf_counter()
    parts = Parallel(n_jobs=2, backend="loky")(
        delayed(_worker)(ov, seeds) for ov in builds.values())
    wall = time.perf_counter() - t0
    out = {"terrain": args.terrain, "seeds": seeds, "total_wall_s": wall,
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                       "processor": platform.processor(), "python": platform.python_version()}}
    for (name, ov), rows in zip(builds.items(), parts):
        summary = summarize(rows)
        summary["overrides"] = ov
        summary["worker_build_s"] = rows[0]["worker_build_s"] if rows else float("nan")
        summary["rows"] = rows
        out[name] = summary
    b, o = out["baseline"], out["optimized"]
    keys = ("median_wall_s", "median_wall_s_verified", "median_iterations", "ms_per_iteration",
            "eval_share", "verified_rate", "worker_build_s")
    out["ratios"] = {k: (b[k] / o[k] if o[k] else float("nan")) for k in keys}
    print(f"\n{args.terrain}, seeds {seeds[0]}..{seeds[-1]}, one core per build, total {wall:.0f} s")
    print(f"{'':26s}{'baseline':>12s}{'optimized':>12s}{'ratio b/o':>12s}")
    for k in keys:
        print(f"{k:26s}{b[k]:12.4g}{o[k]:12.4g}{out['ratios'][k]:12.3g}")
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1, default=str))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
