"""Convergence from random initial guesses: N seeds of one terrain and formulation.

    python bench/convergence.py --terrain flat --formulation robust --seeds 40 --jobs 2 \
        [extra Hydra overrides, e.g. nodes=[11,11,11,5]]

Prints a table and writes docs/bench/convergence-<terrain>-<formulation>.json with the
keys seeds, verified, verified_rate, median_wall_s, median_iterations, best_cot,
median_cot, eval_share, and one row per seed. Each worker process builds the problem and
solver once and solves its share of the seeds (one solve per core).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _worker(overrides, seeds):
    from pipeline.compose import compose
    from pipeline.nlp import build_problem
    from pipeline.solve import build_solver, solve

    cfg = compose(overrides)
    t0 = time.perf_counter()
    prob = build_problem(cfg)
    solver = build_solver(prob)
    build = time.perf_counter() - t0
    rows = []
    for seed in seeds:
        res = solve(cfg, seed=seed, prob=prob, solver=solver)
        rec = res.record()
        rec["worker_build_s"] = build
        rows.append(rec)
        print(f"  seed {seed:3d}: {res.status:28s} verified={res.verified!s:5s} "
              f"it={res.iterations:4d} wall={res.wall_s:6.1f}s cot={res.cot:.4f} "
              f"cot_int={res.cot_integrated:.4f} {res.message.splitlines()[0] if res.message else ''}",
              flush=True)
    return rows


def summarize(rows):
    ok = [r for r in rows if r["verified"]]
    good = [r for r in ok if r["cot_consistent"]]
    walls = [r["wall_s"] for r in rows]
    med = (lambda v: float(statistics.median(v)) if v else float("nan"))
    eval_s = sum(r["eval_s"] for r in rows)
    return {
        "seeds": len(rows),
        "verified": len(ok),
        "verified_rate": len(ok) / len(rows) if rows else 0.0,
        "verified_consistent": len(good),
        "verified_consistent_rate": len(good) / len(rows) if rows else 0.0,
        "ipopt_success": sum(bool(r["success"]) for r in rows),
        "median_wall_s": med(walls),
        "median_wall_s_verified": med([r["wall_s"] for r in ok]),
        "median_iterations": med([r["iterations"] for r in rows]),
        "ms_per_iteration": 1e3 * sum(walls) / max(1, sum(r["iterations"] for r in rows)),
        "best_cot": min((r["cot"] for r in good), default=float("nan")),
        "median_cot": med([r["cot"] for r in good]),
        "median_cot_integrated": med([r["cot_integrated"] for r in good]),
        "median_reg_share": med([r["reg_share"] for r in good]),
        "eval_share": eval_s / sum(walls) if walls else float("nan"),
        "below_0.2": sum(r["cot"] < 0.2 for r in good),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--formulation", default="robust")
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None, help="JSON path (default docs/bench/...)")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    from joblib import Parallel, delayed

    overrides = [f"terrain={args.terrain}", f"formulation={args.formulation}", *args.overrides]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    chunks = [seeds[i::args.jobs] for i in range(args.jobs)]
    t0 = time.perf_counter()
    parts = Parallel(n_jobs=args.jobs, backend="loky")(
        delayed(_worker)(overrides, c) for c in chunks if c)
    wall = time.perf_counter() - t0
    rows = sorted((r for p in parts for r in p), key=lambda r: r["seed"])
    summary = summarize(rows)
    summary.update({"terrain": args.terrain, "formulation": args.formulation,
                    "overrides": overrides, "jobs": args.jobs, "total_wall_s": wall,
                    "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                                "python": platform.python_version()}})
    print(f"\n{args.terrain} / {args.formulation}: {summary['verified']}/{summary['seeds']} "
          f"verified ({summary['verified_rate']:.0%}), {summary['verified_consistent']} with "
          f"consistent COT; median wall {summary['median_wall_s']:.1f} s, median iterations "
          f"{summary['median_iterations']:.0f}, {summary['ms_per_iteration']:.1f} ms/iteration, "
          f"eval share {summary['eval_share']:.0%}; best COT {summary['best_cot']:.4f}, median "
          f"COT {summary['median_cot']:.4f}; total {wall:.0f} s")
    out = Path(args.out) if args.out else ROOT / "docs" / "bench" / \
        f"convergence-{args.terrain}-{args.formulation}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    summary["rows"] = rows
    out.write_text(json.dumps(summary, indent=1, default=str))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
