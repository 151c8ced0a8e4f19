# Self-calibrating piecewise-sigmoid estimator: no mode label, no per-mode fit; re-calibrates
# its stage boundaries and extrema from the last strides after every heel strike
# (see src/gaitexp/estimators/piecewise_online.py). prior=default uses the shipped table.
defaults:
  - /schema/estimator/piecewise_online@_here_
  - _self_
