# @package _global_
# Real-time replay: every test trial is replayed through the streaming path
# (gaitexp.streaming.PhaseTracker at the sensor rate; heel strikes from the streaming twin of the
# configured segmentation, segmenter.online(); the controller reads its latest output every
# control period) closing the loop on the simulated prosthesis (plant=prosthesis).
#   gaitexp +experiment=realtime                                   # foot-IMU trigger (foot_acc), paper period 0.03 s
#   gaitexp +experiment=realtime segmentation=thigh                # thigh-only device (no foot sensor)
#   gaitexp +experiment=realtime segmentation=events smoother.wrap=false  # recorded heel strikes replayed (oracle;
#                                                  no latency to bridge, so no wrap: it would wrap before them)
#   gaitexp +experiment=realtime controller.control_period_s=0.001 # 1 kHz
# Tracker: smoother=kalman_fused (the +experiment=best smoother) that keeps integrating past s = 1
# until a heel strike is reported (wrap) and restarts at the phase the trigger's latency implies
# (reset_lag; a thigh trigger's latency counted from its thigh maximum, reset_anchor=thigh_max),
# with a stride clock that trusts a detected restart less (sigma_time0 0.04, tuned on AB01-AB03),
# and, in a stride restarted from a thigh maximum, a second timing correction where the thigh
# estimator's phase passes the mode's thigh minimum (mid_stride_anchor: thigh_min, learned per
# mode in fit; 0.7 of the difference corrected; off under model_by=global and with foot-IMU or
# recorded heel strikes). The noise settings of the device (sigma_b 0.01: the rate drifts little within a
# stride; time_noise_scale 1.0, thigh_noise_scale 1.5) were chosen subject-wise on HipExo
# (benchmarks/realtime_setting_choice.py, a 27-point grid: 5.17 % LOSO circular s-tilde, 5.40 % with the
# kalman_fused defaults 0.2 / 1.5 / 2.0); docs/streaming.md.
# Trigger: trigger_preset=realtime merges conf/trigger_settings/<segmentation>_realtime.yaml into the
# segmentation: for segmentation=thigh the stance-bump test and the delay cap (20 deg, 0.4, 0.3 s;
# chosen subject-wise, benchmarks/realtime_setting_choice.py), which offline thigh jobs do not get (trigger_preset=offline
# on the command line gives the device the offline trigger).
# Phase metrics then score what the device computed (s_hat/s_tilde/desired replaced, batch kept
# as s_hat_batch/s_tilde_batch); figure realtime_tracking.png is the paper's Fig. (exp) analogue.
defaults:
  - override /controller: virtual_constraint_pd
  - override /plant: prosthesis
  - override /segmentation: foot_acc
  - override /smoother: kalman_fused
  - override /trigger_preset: realtime
  - _self_

smoother:
  thigh_estimator: ${estimator}
  wrap: true
  reset_lag: true
  reset_anchor: thigh_max
  sigma_time0: 0.04
  sigma_b: 0.01  # the device's noise settings, chosen subject-wise on HipExo (see above)
  time_noise_scale: 1.0
  thigh_noise_scale: 1.5
  mid_stride_anchor: thigh_min
  mid_stride_anchor_gain: 0.7  # 70 % of the difference corrected (chosen subject-wise over 0.5-1 on HipExo)
controller:
  control_period_s: 0.03
plant:
  phase_source: stream
  heel_strike_from: trigger
