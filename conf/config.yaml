# hto-sweep: one solve (python -m pipeline.solve) or a sweep (python -m pipeline.run).
# Every group below is type-checked against pipeline/config.py before anything is built.
# Every default has one home: the schema (pipeline/config.py) for every group but robot and
# schedule, whose data live in their YAML files; a group option lists only how it differs.
# The reference of every key: docs/config.md.
defaults:
  - config_schema          # the typed schema (pipeline.config.Config)
  - robot: amber3          # conf/robot/: link lengths, masses, limits
  - terrain: flat          # conf/terrain/: Phi(q) of eq. 16-17 and friction
  - schedule: human4       # conf/schedule/: the contact sequence of Fig. 2 as data
  - formulation: robust    # conf/formulation/: robust (default) or paper (eq. 3-15 as written)
  - solver: ipopt_mumps    # conf/solver/: IPOPT options, linear solver
  - guess: uniform         # conf/guess/: ranges of the random initial guess
  - method: two_stage      # conf/method/: the solve's stages (explore, then polish)
  - sweep: default         # conf/sweep/: name, seeds, workers, backend (python -m pipeline.run)
  - _self_
  - optional experiment: null  # conf/experiment/: table2 (the paper's study), smoke, ...; after
                               # _self_, so that an experiment may set any key
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none


hydra:
  run:
    dir: .
  sweep:                 # --multirun (one terrain per job; joblib runs the seeds inside)
    dir: ${paths.runs}/.multirun/${sweep.name}
    subdir: ${hydra.job.num}
  output_subdir: null
