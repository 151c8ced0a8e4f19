# @package _global_
# The most accurate labelled configuration: the piecewise-sigmoid thigh estimator fused with
# the time since heel strike in smoother=kalman_fused, whose per-mode, per-phase noise tables
# are learned in fit() from the training cycles (the thigh noise from this very estimator).
#   gaitexp dataset=tidy dataset.root=../shared/data/real evaluation=loso +experiment=best
# The fusion weights per mode (smoother.mode_scales) and the gate were chosen by nested
# subject-wise cross-validation on the six shared HipExo subjects AB01-AB06: for each mode, the
# grid point (thigh_noise_scale 1, 2, 4, 8, 1000 x time_noise_scale 0.5, 1.5, 4, 1000) with the
# lowest s̃ RMSE pooled over leave-one-subject-out folds, and for all modes the noise from the
# walker's own recent strides (history_cv_prior_strides: stride time; thigh_history_prior_strides:
# thigh phase); the values below are that choice on all six (per-fold choices, their spread and
# outer scores: docs/results/generalisation.md):
#   python benchmarks/nested_cv_smoother_scales.py --publish docs/results/tables
# 1000 switches a measurement off for that mode (its sigma at the ceiling / no stride-time pull).
# The thigh angle is first mapped onto the training range from the walker's own last 8 strides
# (estimator=piecewise_sigmoid_calibrated: walker_calibration_strides 8, offset and gain; the
# identity counts as walker_calibration_prior_strides 8 strides), chosen by LOSO over the six
# subjects among 8 strides with a prior of 2, 4 or 8 and 16 strides with 8 or 16
# (docs/results/generalisation.md); the nested CV above ran with it on.
# The stride history (n_strides 32: the predicted stride time and the walker's own noise from the
# last 32 strides) and the rate's process noise (sigma_b 0.15) were chosen the same way, by LOSO
# over the six subjects on a partial grid of sigma_b 0.05-0.3 x n_strides 8-64 (25 points), before
# the nested CV, which ran with them.
# The walker's thigh-error ratio is kept per tenth of the stride (thigh_history_bins 10), and each
# stride gets a second timing correction where the thigh estimator passes the mode's thigh minimum:
# a Kalman update with the training strides' spread of that phase as its variance, the phase and
# variance also from the walker's own finished strides (8-stride prior) (smoothers/mid_stride_anchor.py).
# These two were chosen with the HipExo LOSO score and the HipExo -> Xsens transfer in view, before the
# nested CV above, which ran with them (docs/results/generalisation.md).
# All of it (the calibration, the noise from the walker's recent strides, the anchor) is in the C export.
defaults:
  - override /estimator: piecewise_sigmoid_calibrated
  - override /smoother: kalman_fused
  - _self_

smoother:
  thigh_estimator: ${estimator}
  sigma_b: 0.15
  n_strides: 32
  gate: 1
  history_cv_prior_strides: 4
  thigh_history_prior_strides: 8
  thigh_history_bins: 10
  mid_stride_anchor: thigh_min
  mid_stride_anchor_every_stride: true
  mid_stride_anchor_kalman: true
  mid_stride_anchor_walker_prior_strides: 8
  mode_scales:
    LW: {thigh_noise_scale: 4, time_noise_scale: 4}
    RA: {thigh_noise_scale: 1000, time_noise_scale: 1000}
    RD: {thigh_noise_scale: 4, time_noise_scale: 4}
    SA: {thigh_noise_scale: 4, time_noise_scale: 4}
    SD: {thigh_noise_scale: 1, time_noise_scale: 1.5}
    LW-RA: {thigh_noise_scale: 1000, time_noise_scale: 1000}
    RA-LW: {thigh_noise_scale: 4, time_noise_scale: 4}
    LW-RD: {thigh_noise_scale: 2, time_noise_scale: 1.5}
    RD-LW: {thigh_noise_scale: 1000, time_noise_scale: 4}
    LW-SA: {thigh_noise_scale: 1, time_noise_scale: 1.5}
    SA-LW: {thigh_noise_scale: 4, time_noise_scale: 4}
    LW-SD: {thigh_noise_scale: 1, time_noise_scale: 1.5}
    SD-LW: {thigh_noise_scale: 1, time_noise_scale: 1.5}
