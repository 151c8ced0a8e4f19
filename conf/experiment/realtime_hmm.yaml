# @package _global_
# The thigh-only device without a heel-strike trigger: estimator=phase_hmm filters the phase from
# the thigh angle and velocity sample by sample, s̃ = ŝ, controller every 0.03 s on the simulated
# prosthesis as under +experiment=realtime. The device's heel strikes are where its phase wraps
# (plant.heel_strike_from=phase: gaitexp.streaming.PhaseWrap), reported against the recorded ones
# in the trigger report; the smoother restarts there. segmentation=events gives the batch path
# (plant.phase_source=batch) the recorded heel strikes; the phase never reads them.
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
  heel_strike_from: phase
