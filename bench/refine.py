"""Mesh refinement of the same gait: stored gaits re-polished at other node counts.

    python bench/refine.py --run runs/mesh/x1 [--terrains flat ramp_up_0.1] [--gaits 1] \
        [--factors 0.5 1 2] [--jobs 2] [--out docs/bench/refine.json] \
        [key=value overrides of the stored configuration, e.g. method.stages.1.solver.max_iter=500]

``bench/mesh.py`` solves the same *seeds* at each node level, and random seeds at another
mesh may reach another local optimum, so its best COT mixes discretisation error with a
change of basin. Here each of the ``--gaits`` best verified gaits per terrain of a stored run
is carried onto ``factor`` x its interval counts (:func:`pipeline.warmstart.remesh_primal`)
and polished there with the run's own polish steps, without stage 1
(:func:`pipeline.solve.repolish`): the change of its COT with the mesh is the
discretisation error of that gait. Needs a run whose method has a later stage (the default).

Prints a table and writes JSON: per gait and level, verified, COT, its change against the
same gait re-polished at x1, step time and length, polish iterations and wall time.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from pathlib import Path
from typing import Dict, List

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from benchjson import write_json  # noqa: E402


def refine_one(rec, gait: Dict, factor: float, overrides: List[str]) -> Dict:
    """One stored gait (its record and trajectory arrays) re-polished at ``factor`` x its
    intervals: a row of the JSON."""
    from omegaconf import OmegaConf

    from pipeline.compose import to_object
    from pipeline.schedule import scaled_node_counts, trajectory_node_counts
    from pipeline.solve import repolish
    from pipeline.store.configs import record_config

    terrain, seed = str(rec["terrain"]), int(rec["seed"])
    counts = scaled_node_counts(trajectory_node_counts(gait["domain"]), factor)
    cfg = dataclasses.replace(record_config(rec), nodes=counts)
    if overrides:  # dotted keys on the stored configuration, validated by the schema
        cfg = to_object(OmegaConf.merge(OmegaConf.structured(cfg),
                                        OmegaConf.from_dotlist(list(overrides))))
    res = repolish(cfg, gait, seed)
    return {"terrain": terrain, "seed": seed, "source_cot": float(rec["cot"]),
            "factor": factor, "nodes": counts, "verified": bool(res.verified),
            "polish_status": res.polish_status, "cot": float(res.cot),
            "cot_integrated": float(res.cot_integrated), "reg_share": float(res.reg_share),
            "step_time": float(res.step_time), "step_length": float(res.step_length),
            "energy_share": float(res.residuals.get("energy_share", float("nan"))),
            "iterations": int(res.polish_iterations), "wall_s": float(res.polish_wall_s),
            "failed_checks": ",".join(res.failed_checks)}


def _changes(rows: List[Dict]) -> None:
    """Each row's COT change against the same gait at x1 (NaN without a verified x1)."""
    ref = {(r["terrain"], r["seed"]): r["cot"] for r in rows
           if r["factor"] == 1.0 and r["verified"]}
    for r in rows:
        base = ref.get((r["terrain"], r["seed"]), math.nan)
        r["cot_change_vs_x1"] = (r["cot"] / base - 1.0 if r["verified"] and base == base
                                 else math.nan)


def _table(rows: List[Dict]) -> str:
    head = (f"{'terrain':12s} {'seed':>4s} {'source':>8s} {'level':>5s} {'nodes':16s} {'ok':>3s} "
            f"{'COT':>8s} {'integr.':>8s} {'Δ vs x1':>8s} {'step T':>7s} {'step L':>7s} "
            f"{'iter':>5s} {'wall s':>7s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        change = r["cot_change_vs_x1"]
        lines.append(
            f"{r['terrain']:12s} {r['seed']:4d} {r['source_cot']:8.5f} {r['factor']:5g} "
            f"{str(r['nodes']):16s} {'yes' if r['verified'] else 'no':>3s} {r['cot']:8.5f} "
            f"{r['cot_integrated']:8.5f} "
            f"{'' if not math.isfinite(change) else f'{change:+.2%}':>8s} "
            f"{r['step_time']:7.3f} {r['step_length']:7.3f} {r['iterations']:5d} "
            f"{r['wall_s']:7.1f}")
    return "\n".join(lines)


def _parse(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", required=True, help="a stored run folder (a method with a polish stage)")
    ap.add_argument("--terrains", nargs="+", default=["flat", "ramp_up_0.1"])
    ap.add_argument("--gaits", type=int, default=1, help="best verified gaits per terrain")
    ap.add_argument("--factors", nargs="+", type=float, default=[0.5, 1.0, 2.0])
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "refine.json"))
    ap.add_argument("overrides", nargs="*", help="key=value on the stored configuration")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    args = _parse(argv)
    from joblib import Parallel, delayed

    from pipeline import store
    from pipeline.provenance import git_commit

    records = store.load_records(args.run)
    best = records[store.verified_mask(records)].sort_values(["cot", "seed"])
    tasks = [(rec, store.trajectory_arrays(store.load_trajectories(args.run, t, [int(rec.seed)])))
             for t in args.terrains
             for _, rec in best[best["terrain"] == t].head(args.gaits).iterrows()]
    if not tasks:
        print(f"{args.run}: no verified gait of {args.terrains}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows = Parallel(n_jobs=args.jobs)(delayed(refine_one)(rec, gait, f, args.overrides)
                                      for rec, gait in tasks for f in args.factors)
    _changes(rows)
    print(_table(rows))
    out = {"run": args.run, "terrains": args.terrains, "gaits": args.gaits,
           "overrides": args.overrides,
           "factors": args.factors, "rows": rows, "total_wall_s": time.perf_counter() - t0,
           "git_commit": git_commit()}
    write_json(args.out, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
