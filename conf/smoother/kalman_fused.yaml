# Thigh-based phase and time since heel strike fused in one Kalman filter, with per-mode,
# per-phase measurement noise learned from the training cycles (see smoothers/kalman_fused.py).
# thigh_estimator: ${estimator} learns sigma_thigh from the job's own estimator; null uses the
# profile's std / slope instead.
defaults:
  - /schema/smoother/kalman_fused@_here_
  - _self_
