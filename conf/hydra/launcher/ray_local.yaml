# Ray launcher on a local Ray cluster started by the sweep (workstation, CI):
#   gaitexp -m seed=0,1,2,3 hydra/launcher=ray_local [hydra.launcher.ray.init.num_cpus=8]
# A running cluster instead: hydra/launcher=ray hydra.launcher.ray.init.address=auto  (on a node of it)
# or ray://HEAD:10001 (Ray client); use an MLflow server (tracking.uri=http://...) there, see docs/sweeps.md.
defaults:
  - ray
ray:
  init:
    num_cpus: 2
    include_dashboard: false
