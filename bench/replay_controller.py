"""What the impact-aware replay changes: the same stored gaits walked by the old and the
new controller in MuJoCo.

    python bench/replay_controller.py --run RUN [--gaits 3] [--terrains flat,stair_up]

For each terrain of the run, its best ``--gaits`` distinct verified gaits
(:func:`analysis.optima.distinct_gaits`), each replayed with

* ``old``: the clock's touchdown debounced 5 ms, the derivative term on the full velocity
  error, the reference stepping at a switch (the replay before the impact-aware parts);
* one row per part of the new controller switched on alone;
* ``default``: today's :class:`pipeline.validate_config.ValidateConfig`.

Same gains on every terrain; steps as `make validate` (flat 20, ramps 12, stairs 10).
Nothing is stored in the run; prints a table and writes docs/bench/replay-controller.json.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

STEPS = {"flat": 20, "stair_up": 10, "stair_down": 10}  # ramps: 12


def controllers(base):
    """(label, ValidateConfig) of every controller compared."""
    old = replace(base, touchdown_debounce=0.005, impact_window=0.0, reference_blend=0.0)
    return [("old", old),
            ("no lag", replace(old, touchdown_debounce=base.touchdown_debounce)),
            ("projection", replace(old, impact_window=base.impact_window)),
            ("blend", replace(old, reference_blend=base.reference_blend)),
            ("default", base)]


def row_of(terrain, gait, label, v, r, cot_opt):
    timing = [t for _, _, t in r.impacts if np.isfinite(t)]
    return {"terrain": terrain, "gait": int(gait["gait"]), "seed": int(gait["best_seed"]),
            "controller": label, "steps": r.steps_completed, "of": v.steps,
            "fell": r.fall_reason, "sequence_match_rate": r.sequence_match_rate,
            "cot_sim": r.cot_sim, "cot_opt": cot_opt, "cot_ratio": r.cot_sim / cot_opt,
            "feedback_share": r.feedback_share, "max_rms_rad": max(r.rms.values()),
            "impact_timing_ms": [round(1e3 * t, 2) for t in timing],
            "touchdowns_missed": sum(1 for _, _, t in r.impacts if not np.isfinite(t))}


def main(argv=None):
    from analysis.optima import distinct_gaits
    from benchjson import write_json
    from pipeline.compose import load_terrain
    from pipeline.sim import simulate
    from pipeline.store import load_records
    from pipeline.validate import load_gait
    from pipeline.validate_config import ValidateConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", required=True)
    ap.add_argument("--gaits", type=int, default=1)
    ap.add_argument("--terrains", default="")
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "replay-controller.json"))
    args = ap.parse_args(argv)
    gaits = distinct_gaits(load_records(args.run))
    if args.terrains:
        gaits = gaits[gaits["terrain"].isin(args.terrains.split(","))]
    rows = []
    print(f"{'terrain':14s} {'gait':>4s} {'seed':>4s} {'controller':11s} {'steps':>6s} "
          f"{'as sched.':>9s} {'COT sim/opt':>11s} {'feedback':>8s} {'RMS rad':>8s}")
    for _, gait in gaits[gaits["gait"] <= args.gaits].iterrows():
        terrain = gait["terrain"]
        rec, cfg, traj, geom, sched = load_gait(Path(args.run), terrain, int(gait["best_seed"]))
        base = replace(ValidateConfig(), terrain=load_terrain(terrain),
                       steps=STEPS.get(terrain, 12), gif=False)
        for label, v in controllers(base):
            r = simulate(geom, cfg.terrain, sched, traj, v)
            row = row_of(terrain, gait, label, v, r, float(rec["cot"]))
            rows.append(row)
            print(f"{terrain:14s} {row['gait']:4d} {row['seed']:4d} {label:11s} "
                  f"{r.steps_completed:3d}/{v.steps:<2d} {r.sequence_match_rate:9.0%} "
                  f"{row['cot_ratio']:11.2f} {r.feedback_share:8.0%} "
                  f"{row['max_rms_rad']:8.4f}", flush=True)
    write_json(args.out, {"what": "stored gaits replayed by the old and new controller",
                          "run": str(args.run), "rows": rows})


if __name__ == "__main__":
    main()
