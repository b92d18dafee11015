# @package _global_
# The gaits the paper walked on AMBER 3 (Sec. V-D): level ground and the 5 degree downslope,
# and stair ascent and descent (ours), 8 random guesses each; `make validate` replays the
# best of each in MuJoCo (pipeline.validate, with robustness=true) and writes one report.
# One sub-run per variant in ${paths.runs}/validation/<variant>/, resumable like any sweep.
# The terrain-contact formulation of issue 13 (docs/validation.md, "Which gaits"; not yet
# Table II's defaults), the same on every terrain except the clearance of stair descent:
#   - the swing clearance along the whole swing, Phi >= 1 cm sin(pi s) for the swing heel
#     and toe: with the one-node clearance the swing toe scuffs and the downslope gait falls;
#     stair descent keeps the one-node clearance (2 cm along the swing: 2 of 6 seeds
#     infeasible; 1 cm: its best gait falls after 9 of 10 steps in MuJoCo);
#   - one contact-acceleration row per contact and domain (the odd-even mode);
#   - on stairs, the envelope stair (never below the real stair, eq. 17).
formulation:
  clearance_profile: sine
  clearance: 0.01
  acceleration_rows: once_per_domain
sweep:
  name: validation
  seeds: 8
  variants:
    - {name: level, overrides: ["sweep.terrains=[flat,ramp_down_5deg]"]}
    - {name: stair_up, overrides: ["terrain=stair_up", "terrain.stair_shape=envelope"]}
    - {name: stair_down, overrides: ["terrain=stair_down", "terrain.stair_shape=envelope",
                                     "formulation.clearance_profile=node",
                                     "formulation.clearance=0.02"]}
