# @package _global_
# A few-minute sweep: 4 seeds at reduced node counts (python -m pipeline.run sweep=smoke).
sweep:
  name: smoke
  terrains: []
  seeds: 4
  n_jobs: 2
  force: false
  backend: loky
  dask_address: null
  watchdog_s: 60.0
  store_trajectories: true
  dask_timeout_s: 30.0
  debug_crash_seeds: []   # test-only (see conf/sweep/default.yaml)
  debug_hang_seeds: []
  variants: []            # named override sets, one sub-run each (conf/sweep/default.yaml)
nodes: [11, 11, 11, 5]
