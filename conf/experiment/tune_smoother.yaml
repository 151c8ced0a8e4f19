# @package _global_
# Tune the Kalman smoother's noise parameters per mode on training subjects, report held-out.
#   1. grid on the training subjects (leave-one-subject-out within them, so profiles are never
#      fitted on the scored subject):
#        gaitexp -m +experiment=tune_smoother hydra/launcher=joblib hydra.launcher.n_jobs=2 \
#            hydra.sweep.dir=outputs/tune_smoother
#   2. best grid point per mode on the training subjects, then those settings (and the
#      defaults) on the held-out subjects SYN05, SYN06:
#        python -m gaitexp.entry.tune --sweep-dir outputs/tune_smoother --held-out SYN05,SYN06
# Resumable like any sweep (tracking.resume). Grid: 3 x 3 x 3 = 27 jobs.
defaults:
  - override /dataset: synthetic
  - override /smoother: kalman
  - override /evaluation: loso
  - _self_

name: tune_smoother
dataset:
  n_subjects: 6
  strides_per_mode: 6
  subjects: [SYN01, SYN02, SYN03, SYN04]   # training subjects only; SYN05, SYN06 held out
figures:
  enabled: false

hydra:
  sweeper:
    params:
      # brackets the defaults (0.15 / 2.0 / 7.0) by ~x3 each way
      smoother.sigma_b: 0.05,0.15,0.5      # process noise of the phase rate (1/s per sqrt(s))
      smoother.sigma_d1: 0.7,2.0,6.0       # measurement noise of s_hat
      smoother.sigma_d2: 2.5,7.0,20.0      # measurement noise of d s_hat / dt (1/s)
