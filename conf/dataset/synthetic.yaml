# Embedded synthetic gait generator (gaitexp.datasets.synthetic): all 13 paper modes by default
defaults:
  - /schema/dataset/synthetic@_here_
  - _self_
seed: ${seed}
