# The paper's piecewise-sigmoid thigh model reading the thigh angle mapped onto the training range
# from the walker's own last 8 strides (offset and gain; the identity counts as 8 strides), see
# estimators/thigh_calibration.py. In the C export too (docs/export.md).
defaults:
  - /schema/estimator/piecewise_sigmoid_calibrated@_here_
  - _self_
