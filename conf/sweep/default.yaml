# A sweep: seeds 0 .. seeds-1 of random initial guesses on each terrain.
name: default            # results go to ${paths.runs}/<name>/
terrains: []             # empty: the terrain selected with terrain=...
seeds: 200               # replicates per terrain (Sec. V-C: 200)
n_jobs: 2                # worker processes (one solve per core)
force: false             # true: recompute seeds that already have a valid record
backend: loky            # loky | dask | sequential
dask_address: null       # tcp://scheduler:8786 for backend=dask
watchdog_s: 60.0         # s past solver.max_wall_time before a solve is killed
store_trajectories: true
dask_timeout_s: 30.0     # s to reach the scheduler, see a worker and check the workers' code
# Test-only (tests/test_run.py): these seeds kill their worker (SIGSEGV) / hang it, to
# exercise crash isolation and the watchdog. Leave empty; not part of the config hash.
debug_crash_seeds: []
debug_hang_seeds: []
# Named variants, one sub-run each in ${paths.runs}/<name>/<variant>/ with its own config hash:
# [{name: v0.30, overrides: ["formulation.min_speed=0.3"]}, ...] (conf/experiment/speed.yaml)
variants: []
