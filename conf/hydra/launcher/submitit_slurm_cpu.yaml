# SLURM through submitit, one CPU job per sweep job (edit partition/account for your cluster):
#   gaitexp -m seed=range(100) hydra/launcher=submitit_slurm_cpu hydra.launcher.partition=cpu \
#       tracking.uri=http://MLFLOW_HOST:5000
defaults:
  - submitit_slurm
timeout_min: 30
cpus_per_task: 1
mem_gb: 4
nodes: 1
tasks_per_node: 1
array_parallelism: 64
