# python -m pipeline.validate run=runs/<sweep> terrain=flat steps=20 [seed=k]
# Replays the best verified gait of a stored run in MuJoCo (pipeline/sim.py) and checks the
# collocation drift (pipeline/drift.py); the outcome goes to runs/<sweep>/validation/.
# Every key is typed by pipeline.validate_config.ValidateConfig.
defaults:
  - validate_schema
  - terrain: flat      # which terrain's gait (a run's terrains: conf/terrain/<name>.yaml)
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

run: runs/validation
steps: 20
# PD gains [hip, knee, ankle] (README, "Validation in MuJoCo": how they were chosen)
kp: [3000.0, 3000.0, 1000.0]
kd: [60.0, 60.0, 20.0]

hydra:
  run:
    dir: .
  output_subdir: null
