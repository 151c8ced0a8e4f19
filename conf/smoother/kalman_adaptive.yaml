# The paper's Kalman smoother + rate seeded from the previous strides, stride-time fusion,
# Huber-gated thigh measurement, monotone output (see smoothers/kalman_adaptive.py).
defaults:
  - /schema/smoother/kalman_adaptive@_here_
  - _self_
