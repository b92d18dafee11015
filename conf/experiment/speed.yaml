# @package _global_
# Cost of transport against speed (issue 12, deliverable 5): the same 20 random guesses on flat
# ground under each lower bound on the average speed (formulation.min_speed, m/s), default
# nodes. One sub-run per variant in ${paths.runs}/speed/<variant>/ (python -m pipeline.run
# experiment=speed; make speed); the figure and table: python -m analysis.speed --run runs/speed
sweep:
  name: speed
  seeds: 20
  terrains: [flat]
  variants:
    - {name: v0.30, overrides: ["formulation.min_speed=0.3"]}
    - {name: v0.40, overrides: ["formulation.min_speed=0.4"]}
    - {name: v0.50, overrides: ["formulation.min_speed=0.5"]}
    - {name: v0.60, overrides: ["formulation.min_speed=0.6"]}
    - {name: v0.70, overrides: ["formulation.min_speed=0.7"]}
    - {name: v0.80, overrides: ["formulation.min_speed=0.8"]}
    - {name: v1.00, overrides: ["formulation.min_speed=1.0"]}
