# @package _global_
# The gaits the paper walked on AMBER 3 (Sec. V-D): level ground and the 5 degree downslope,
# and stair ascent and descent (ours), 8 random guesses each; `make validate` replays the
# best of each in MuJoCo (pipeline.validate, with robustness=true) and writes one report.
# One sub-run per variant in ${paths.runs}/validation/<variant>/, resumable like any sweep.
# The terrain-contact formulation of issue 13 (docs/validation.md, "Which gaits"):
#   - the swing clearance along the whole swing (sine, 2 cm mid-swing) on level ground and
#     ramps: with the one-node clearance the swing toe scuffs and the downslope gait falls;
#   - on stairs, the envelope stair (never below the real stair, eq. 17) and one
#     contact-acceleration row per contact and domain (the odd-even mode); ascent also
#     with the sine clearance (without it the swing toe enters the riser), descent with
#     the one-node clearance (with the sine, 2 of seeds 0-5 end infeasible).
sweep:
  name: validation
  seeds: 8
  variants:
    - {name: level, overrides: ["sweep.terrains=[flat,ramp_down_5deg]",
                                "formulation.clearance_profile=sine"]}
    - {name: stair_up, overrides: ["terrain=stair_up", "terrain.stair_shape=envelope",
                                   "formulation.acceleration_rows=once_per_domain",
                                   "formulation.clearance_profile=sine"]}
    - {name: stair_down, overrides: ["terrain=stair_down", "terrain.stair_shape=envelope",
                                     "formulation.acceleration_rows=once_per_domain"]}
