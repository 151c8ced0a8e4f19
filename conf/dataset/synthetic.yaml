# Embedded synthetic gait generator (gaitexp.datasets.synthetic): all 13 paper modes by default
defaults:
  - base_synthetic
  - _self_
seed: ${seed}
