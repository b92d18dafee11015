# hto-sweep: one solve (python -m pipeline.solve) or a sweep (python -m pipeline.run).
# Every group below is type-checked against pipeline/config.py before anything is built.
defaults:
  - config_schema          # the typed schema (pipeline.config.Config)
  - robot: amber3          # conf/robot/: link lengths, masses, limits
  - terrain: flat          # conf/terrain/: Phi(q) of eq. 16-17 and friction
  - schedule: human4       # conf/schedule/: the contact sequence of Fig. 2 as data
  - formulation: robust    # conf/formulation/: robust (default) or paper (eq. 3-15 as written)
  - solver: ipopt_mumps    # conf/solver/: IPOPT options, linear solver
  - guess: uniform         # conf/guess/: ranges of the random initial guess
  - verify: default        # conf/verify/: tolerances of the independent verification
  - sweep: default         # conf/sweep/: name, seeds, workers, backend (python -m pipeline.run)
  - _self_
  - optional experiment: null  # conf/experiment/: table2 (the paper's study), smoke, ...; after
                               # _self_, so that an experiment may set any key
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

base_seed: 0      # with (terrain, seed) it seeds the random initial guess
seed: 0           # replicate index of a single solve
# nodes: [11,11,11,5] overrides the schedule's node counts (default: the schedule's own;
# not set here so that sweep=smoke can set it)
output: text      # text (key: value lines) or json
paths:
  runs: runs      # every output goes under this folder

hydra:
  run:
    dir: .
  sweep:                 # --multirun (one terrain per job; joblib runs the seeds inside)
    dir: ${paths.runs}/.multirun/${sweep.name}
    subdir: ${hydra.job.num}
  output_subdir: null
