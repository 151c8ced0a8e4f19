# @package _global_
# The most accurate labelled configuration: the piecewise-sigmoid thigh estimator fused with
# the time since heel strike in smoother=kalman_fused, whose per-mode, per-phase noise tables
# are learned in fit() from the training cycles (the thigh noise from this very estimator).
#   gaitexp dataset=tidy dataset.root=../shared/data/real evaluation=loso +experiment=best
# Smoother scales (thigh_noise_scale, time_noise_scale, gate) were chosen on AB01-AB03 only
# (LOSO within them); see docs/results/accuracy_by_mode.md.
defaults:
  - override /estimator: piecewise_sigmoid
  - override /smoother: kalman_fused
  - _self_

smoother:
  thigh_estimator: ${estimator}
