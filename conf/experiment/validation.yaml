# @package _global_
# The gaits the paper walked on AMBER 3 (Sec. V-D): level ground and the 5 degree downslope,
# and stair ascent and descent (ours), 8 random guesses each; `make validate` replays the
# best of each in MuJoCo (pipeline.validate, with robustness=true) and writes one report.
# One sub-run per variant in ${paths.runs}/validation/<variant>/, resumable like any sweep.
# The formulation is Table II's default (issue 13): swing clearance along the whole swing,
# one contact-acceleration row per contact and domain, the envelope stair, and on stair
# descent the one-node clearance (formulation.per_terrain; docs/validation.md).
sweep:
  name: validation
  seeds: 8
  variants:
    - {name: level, overrides: ["sweep.terrains=[flat,ramp_down_5deg]"]}
    - {name: stair_up, overrides: ["terrain=stair_up"]}
    - {name: stair_down, overrides: ["terrain=stair_down"]}
