# @package _global_
# The thigh-only device without a heel-strike trigger: estimator=phase_hmm filters the phase from
# the thigh angle and velocity sample by sample (a heel strike is where its phase wraps), s̃ = ŝ,
# controller every 0.03 s on the simulated prosthesis as under +experiment=realtime.
# segmentation=events only replays the recorded heel strikes for the plant's bookkeeping: the
# phase never reads them (the estimator ignores heel strikes), so the job has no trigger report.
defaults:
  - override /controller: virtual_constraint_pd
  - override /plant: prosthesis
  - override /segmentation: events
  - override /estimator: phase_hmm
  - override /smoother: none
  - _self_

controller:
  control_period_s: 0.03
plant:
  phase_source: stream
  heel_strike_from: trigger
