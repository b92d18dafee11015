"""How the PD gains of the MuJoCo replay were chosen: steps walked per gain scale.

    python bench/validation_gains.py [--run runs/validation]

Replays the best verified gait of each terrain (flat 20 steps, ramp_down_5deg 12) with the
default gains scaled by 0.1, 0.33, 1 and 3.3 (Kd scaled by the square root, so the damping
ratio stays), plus stiffer contacts (solref 2 ms, 0.25 ms step) at the default gains.
Nothing is stored in the run; prints a table and writes docs/bench/validation-gains.json.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv=None):
    from pipeline.validate_config import ValidateConfig
    from pipeline.compose import load_terrain
    from pipeline.sim import simulate
    from pipeline.validate import load_gait

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=str(ROOT / "runs" / "validation"))
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "validation-gains.json"))
    args = ap.parse_args(argv)
    base = ValidateConfig()
    rows = []
    for terrain, steps in (("flat", 20), ("ramp_down_5deg", 12)):
        rec, cfg, traj, geom, sched = load_gait(Path(args.run), terrain, None)
        variants = [(f"gains x{k:g}", replace(base, kp=[g * k for g in base.kp],
                                              kd=[g * math.sqrt(k) for g in base.kd]))
                    for k in (0.1, 0.33, 1.0, 3.3)]
        variants.append(("stiff contacts", replace(base, solref=[0.002, 1.0], timestep=0.00025)))
        for label, v in variants:
            v = replace(v, terrain=load_terrain(terrain), steps=steps)
            r = simulate(geom, cfg.terrain, sched, traj, v)
            row = {"terrain": terrain, "seed": int(rec["seed"]), "variant": label,
                   "kp": v.kp, "kd": v.kd, "steps": r.steps_completed, "of": steps,
                   "fell": r.fall_reason, "max_rms_rad": max(r.rms.values()),
                   "sequence_match_rate": r.sequence_match_rate, "cot_sim": r.cot_sim}
            rows.append(row)
            print(f"{terrain:15s} {label:15s} steps {r.steps_completed:2d}/{steps}  "
                  f"max RMS {row['max_rms_rad']:.4f} rad  as scheduled "
                  f"{r.sequence_match_rate:4.0%}  {r.fall_reason}", flush=True)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(rows, indent=1, default=str))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
