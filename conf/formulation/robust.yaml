# Our default: the paper's generalized contact constraints (same variables and rows in
# every domain, only bounds change), with the departures of docs/formulation.md. Every key
# but per_terrain is the schema's default (pipeline/config.py, FormulationConfig).
name: robust
# Stair descent keeps the one-node clearance: 1 cm along the swing, its best gait fell after
# 9 of 10 steps in MuJoCo; 2 cm along the swing, 2 of 6 seeds infeasible (docs/validation.md).
# Stairs bound each domain as the per-interval caps [5, 40] ms did at the default nodes
# (heel strike >= 50 ms, toe strike <= 80 ms): with [0.01, 0.4] s stage 1 shortened heel
# strike to 10 ms and the foot entered the stair corner (docs/benchmarks.md).
per_terrain:
  stair_down:
    clearance_profile: node
    clearance: 0.02
    domain_duration_bounds: &stair_durations
      {flat_foot: [0.05, 0.4], heel_off: [0.05, 0.4], heel_strike: [0.05, 0.4], toe_strike: [0.01, 0.08]}
  stair_up: {domain_duration_bounds: *stair_durations}
