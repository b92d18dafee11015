"""What the walkability bounds cost and buy: the same seeds solved with and without them,
each verified gait replayed in MuJoCo.

    python bench/walkability.py [--terrain flat] [--seeds 0,1] [--nodes 21,21,21,5]
        [--variant "name:override override ..."]...

Default variants: ``default`` (today's configuration) and ``walkable`` (impacts inside the
friction cone, touch-down at most 0.5 m/s, 50 N on every stance contact before an
impact). Per solve: verified, iterations, wall time, COT, the impact impulse's friction
ratio, touch-down speeds, the smallest stance load, the two COT integrals; per replay
(the default controller, `make validate`'s steps): steps walked, contact sequence as
scheduled, simulated COT / optimized, the feedback's share of |torque|. Prints a table and
writes docs/bench/walkability-<terrain>.json.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

VARIANTS = {
    "default": [],
    "walkable": ["formulation.impulse_friction=true", "formulation.touchdown_speed=[0.5,0.5]",
                 "formulation.stance_load=50"],
}


def replay(cfg, res):
    """The default controller's walk of a solved gait (its own mesh)."""
    from pipeline.compose import load_terrain
    from pipeline.robot import build_geometry
    from pipeline.schedule import ContactSchedule, trajectory_node_counts
    from pipeline.sim import simulate
    from pipeline.validate_config import ValidateConfig
    from replay_controller import STEPS  # make validate's steps per terrain

    geom = build_geometry(cfg.robot)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot,
                                        trajectory_node_counts(res.trajectory["domain"]))
    v = replace(ValidateConfig(), terrain=load_terrain(cfg.terrain.name), gif=False,
                steps=STEPS.get(cfg.terrain.name, 12))
    return simulate(geom, cfg.terrain, sched, res.trajectory, v), v.steps


def main(argv=None):
    from benchjson import write_json
    from pipeline.compose import compose
    from pipeline.solve import solve

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--nodes", default="")
    ap.add_argument("--variant", action="append", default=[])
    ap.add_argument("--out", default="")
    args = ap.parse_args(argv)
    variants = dict(VARIANTS) if not args.variant else {
        v.split(":", 1)[0]: v.split(":", 1)[1].split() for v in args.variant}
    nodes = [f"nodes=[{args.nodes}]"] if args.nodes else []
    rows = []
    for name, extra in variants.items():
        cfg = compose([f"terrain={args.terrain}", *nodes, *extra])
        for seed in (int(s) for s in args.seeds.split(",")):
            res = solve(cfg, seed=seed)
            m = res.metrics
            row = {"variant": name, "overrides": extra, "seed": seed, "status": res.status,
                   "verified": res.verified, "failed": res.failed_checks,
                   "iterations": [res.stage1_iterations, res.polish_iterations],
                   "wall_s": res.stage1_wall_s + res.polish_wall_s, "cot": res.cot,
                   "cot_integrated_velocity": m.get("cot_integrated_velocity"),
                   **{k: m.get(k) for k in ("max_impulse_friction_ratio",
                                            "touchdown_normal_speed",
                                            "touchdown_tangential_speed", "min_stance_load",
                                            "mid_swing_height")}}
            row["cot_integrated"] = res.cot_integrated
            if res.verified:
                r, steps = replay(cfg, res)
                row.update(steps=r.steps_completed, of=steps, fell=r.fall_reason,
                           sequence_match_rate=r.sequence_match_rate,
                           cot_ratio=r.cot_sim / res.cot, feedback_share=r.feedback_share)
            rows.append(row)
            print(f"{name:9s} seed {seed:2d} {res.status[:12]:12s} verified {res.verified!s:5s} "
                  f"COT {res.cot:.4f} it {row['iterations']} {row['wall_s']:6.1f} s  "
                  f"cone {row['max_impulse_friction_ratio'] or 0:.2f}  touchdown "
                  f"{row['touchdown_normal_speed'] or 0:.2f}/"
                  f"{row['touchdown_tangential_speed'] or 0:.2f} m/s  stance "
                  f"{row['min_stance_load'] or 0:5.1f} N  walk {row.get('steps', '-')}/"
                  f"{row.get('of', '-')} as sched. {row.get('sequence_match_rate', 0):.0%} "
                  f"COT sim/opt {row.get('cot_ratio', float('nan')):.1f}", flush=True)
    out = args.out or str(ROOT / "docs" / "bench" / f"walkability-{args.terrain}.json")
    write_json(out, {"what": "walkability bounds: solves and their MuJoCo replays",
                     "terrain": args.terrain, "nodes": args.nodes or "default", "rows": rows})


if __name__ == "__main__":
    main()
