# @package _global_
# The gaits the paper walked on AMBER 3 (Sec. V-D): level ground and the 5 degree downslope,
# and stair ascent and descent (ours), 8 random guesses each; `make validate` replays the
# best of each in MuJoCo (pipeline.validate, with robustness=true) and writes one report.
# One sub-run per variant in ${paths.runs}/validation/<variant>/, resumable like any sweep.
# One terrain-contact formulation for every terrain (issue 13; docs/validation.md, "Which
# gaits"; not yet Table II's defaults):
#   - the swing clearance along the whole swing, Phi >= 1 cm sin(pi s) for the swing heel
#     and toe: with the one-node clearance the swing toe scuffs and the downslope gait falls;
#     2 cm costs stair descent 2 of 6 seeds (infeasible);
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
    - {name: stair_down, overrides: ["terrain=stair_down", "terrain.stair_shape=envelope"]}
