"""Mesh convergence: the same seeds at ×0.5, ×1 and ×2 Hermite-Simpson intervals per domain.

    python bench/mesh.py --terrains flat ramp_up_0.1 --seeds 20 --duration 0.01 0.4 \
        [--factors 0.5 1 2] [--jobs 1] [--name mesh] [--out docs/bench/mesh.json] \
        [extra Hydra overrides, e.g. solver.max_iter=1500]

Each node level is one variant of :mod:`pipeline.variants` (``nodes=[...]``), stored as its
own sub-run ``<paths.runs>/<name>/x<factor>/`` (resumable: rerunning the same command skips
what is stored). A domain of M nodes has (M - 1)/2 intervals; a level multiplies them by the
factor (at least one), so [21,21,21,5] gives [11,11,11,3], [21,21,21,5] and [41,41,41,9].
The comparison is meaningful only with domain-duration bounds (``--duration LO HI``, i.e.
``formulation.duration_bounds``, or per domain ``formulation.domain_duration_bounds``): the
per-interval ``formulation.dt_bounds`` give each node count another feasible set of durations.

Prints a table and writes docs/bench/mesh.json: per terrain and node level, verified/seeds,
best and median COT of the verified solves, step time and length of the best gait, median
iterations and wall time of all solves, and the best COT's relative change against ×1.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Dict, List, Sequence

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def level_name(factor: float) -> str:
    """The variant (folder) name of a node level: ``x0.5``, ``x1``, ``x2``."""
    return f"x{factor:g}"


def node_levels(nodes: Sequence[int], factors: Sequence[float]) -> Dict[str, List[int]]:
    """Node counts per domain at each factor of the interval count (odd counts, >= 3).

    Parameters
    ----------
    nodes : sequence of int
        The reference node counts M_n (odd).
    factors : sequence of float
        Multipliers of the interval counts (M_n - 1)/2; rounded, at least one interval.

    Returns
    -------
    dict of str to list of int
        :func:`level_name` -> node counts, e.g. ``{"x0.5": [11, 11, 11, 3], ...}``.
    """
    from pipeline.schedule import scaled_node_counts

    return {level_name(f): scaled_node_counts(nodes, f) for f in factors}


def _median(values) -> float:
    values = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(statistics.median(values)) if values else math.nan


def summarize(records, seeds: int) -> Dict:
    """One terrain at one node level: the keys of docs/bench/mesh.json's rows."""
    from pipeline.store import verified_mask

    recs = records[records["seed"] < seeds]
    ok = recs[verified_mask(recs)].sort_values(["cot", "seed"]) if len(recs) else recs
    best = ok.iloc[0] if len(ok) else None
    return {"seeds": int(len(recs)), "verified": int(len(ok)),
            "best_cot": float(best["cot"]) if best is not None else math.nan,
            "median_cot": _median(ok["cot"]),
            "best_seed": int(best["seed"]) if best is not None else None,
            "best_step_time": float(best["step_time"]) if best is not None else math.nan,
            "best_step_length": float(best["step_length"]) if best is not None else math.nan,
            "best_speed": float(best["speed"]) if best is not None else math.nan,
            "median_iterations": _median(recs["iterations"]),
            "median_wall_s": _median(recs["wall_s"])}


def _table(rows: List[Dict]) -> str:
    head = (f"{'terrain':14s} {'level':6s} {'nodes':16s} {'verified':>9s} {'best COT':>9s} "
            f"{'Δ vs x1':>8s} {'median':>8s} {'step T':>7s} {'step L':>7s} {'iter':>6s} "
            f"{'wall s':>7s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        change = r["best_cot_change_vs_x1"]
        lines.append(
            f"{r['terrain']:14s} {r['level']:6s} {str(r['nodes']):16s} "
            f"{r['verified']:>4d}/{r['seeds']:<4d} {r['best_cot']:9.4f} "
            f"{'' if not math.isfinite(change) else f'{change:+.1%}':>8s} {r['median_cot']:8.4f} "
            f"{r['best_step_time']:7.3f} {r['best_step_length']:7.3f} "
            f"{r['median_iterations']:6.0f} {r['median_wall_s']:7.1f}")
    return "\n".join(lines)


def _parse(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrains", nargs="+", default=["flat", "ramp_up_0.1"])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--duration", nargs=2, type=float, default=None, metavar=("LO", "HI"),
                    help="s, bounds of every domain's duration (formulation.duration_bounds); "
                         "default: the composed config's")
    ap.add_argument("--factors", nargs="+", type=float, default=[0.5, 1.0, 2.0])
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (sweep.n_jobs)")
    ap.add_argument("--name", default="mesh", help="the run folder under paths.runs")
    ap.add_argument("--out", default=None, help="JSON path (default docs/bench/mesh.json)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for every level")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    args = _parse(argv)
    from pipeline.config import ConfigError
    from pipeline.run import run_variants
    from pipeline.store import load_records
    from pipeline.variants import compose_anywhere

    overrides = [*args.overrides, f"sweep.name={args.name}", f"sweep.seeds={args.seeds}",
                 f"sweep.n_jobs={args.jobs}", "sweep.terrains=[" + ",".join(args.terrains) + "]"]
    if args.duration:
        overrides.append(f"formulation.duration_bounds=[{args.duration[0]},{args.duration[1]}]")
    try:
        base = compose_anywhere(overrides)
        f = base.formulation
        domains = [d.name for d in base.schedule.domains]
        if f.duration_bounds is None and not set(domains) <= set(f.domain_duration_bounds):
            raise ConfigError("formulation.duration_bounds: mesh convergence needs domain-"
                              "duration bounds (--duration LO HI): the per-interval dt_bounds "
                              "give every node count another feasible set")
        reference = base.nodes or [d.nodes for d in base.schedule.domains]
        levels = node_levels(reference, args.factors)
        variants = [{"name": name, "overrides": ["nodes=[" + ",".join(map(str, n)) + "]"]}
                    for name, n in levels.items()]
        t0 = time.perf_counter()
        run_variants(overrides, progress=os.environ.get("HTO_PROGRESS") == "1",
                     variants=variants)
        wall = time.perf_counter() - t0
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        return 2
    root = Path(base.paths.runs) / base.sweep.name
    x1 = level_name(1.0)
    rows = []
    for terrain in args.terrains:
        for name, nodes in levels.items():
            recs = load_records(root / name)
            rows.append({"terrain": terrain, "level": name, "nodes": nodes,
                         **summarize(recs[recs["terrain"] == terrain], args.seeds)})
        ref = next((r["best_cot"] for r in rows if r["terrain"] == terrain and r["level"] == x1),
                   math.nan)
        for r in (r for r in rows if r["terrain"] == terrain):
            r["best_cot_change_vs_x1"] = r["best_cot"] / ref - 1 if ref > 0 else math.nan
    print("\n" + _table(rows))
    from pipeline.provenance import git_commit

    out = Path(args.out) if args.out else ROOT / "docs" / "bench" / "mesh.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    summary = {"terrains": args.terrains, "seeds": args.seeds, "factors": args.factors,
               "duration_bounds": f.duration_bounds,
               "domain_duration_bounds": dict(f.domain_duration_bounds),
               "reference_nodes": reference, "overrides": overrides, "run": str(root),
               "jobs": args.jobs, "total_wall_s": wall, "git_commit": git_commit(),
               "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                           "python": platform.python_version()},
               "notes": "COT medians over the verified solves; iterations and wall time over "
                        "all solves; best_cot_change_vs_x1 = best COT / best COT at x1 - 1",
               "rows": rows}
    out.write_text(json.dumps(summary, indent=1, default=str))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
