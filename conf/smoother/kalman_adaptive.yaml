# The paper's Kalman smoother + rate seeded from the previous strides, stride-time fusion,
# Huber-gated thigh measurement, monotone output (see smoothers/kalman_adaptive.py).
defaults:
  - base_kalman_adaptive
  - _self_
