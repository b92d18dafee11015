# @package hydra.launcher
# Slurm through hydra-submitit-launcher: one job per terrain, joblib (loky) inside the job.
#   python -m pipeline.run --multirun hydra/launcher=slurm experiment=table2 \
#       terrain=flat,ramp_down_0.1,ramp_down_0.2,ramp_up_0.1,ramp_up_0.2,stair_down,stair_up \
#       sweep.terrains=[] sweep.n_jobs=16 hydra.launcher.cpus_per_task=16
defaults:
  - submitit_slurm
timeout_min: 720
cpus_per_task: 16
tasks_per_node: 1
mem_gb: 16
nodes: 1
partition: null
name: hto-sweep
