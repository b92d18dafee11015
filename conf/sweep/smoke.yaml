# A few-minute sweep: 4 seeds, reduced node counts (set by experiment=smoke or nodes=...).
name: smoke
terrains: []
seeds: 4
n_jobs: 2
force: false
backend: loky
dask_address: null
watchdog_s: 60.0
store_trajectories: true
