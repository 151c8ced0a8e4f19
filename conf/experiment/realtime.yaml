# @package _global_
# Real-time replay: every test trial is replayed through the streaming path
# (gaitexp.streaming.PhaseTracker at the sensor rate, heel strikes from the online foot-IMU
# trigger; the controller reads its latest output every control period) closing the loop on the simulated prosthesis (plant=prosthesis).
#   gaitexp +experiment=realtime                                   # paper period, 0.03 s
#   gaitexp +experiment=realtime controller.control_period_s=0.001 # 1 kHz
#   gaitexp -m +experiment=realtime controller.control_period_s=0.03,0.001
# Phase metrics then score what the device computed (s_hat/s_tilde/desired replaced, batch kept
# as s_hat_batch/s_tilde_batch); figure realtime_tracking.png is the paper's Fig. (exp) analogue.
defaults:
  - override /controller: virtual_constraint_pd
  - override /plant: prosthesis
  - override /segmentation: foot_acc
  - _self_

segmentation:      # batch reference (kept as *_batch columns): no look-ahead, same threshold as the trigger
  mark: crossing
  threshold_mps2: 18.0
controller:
  control_period_s: 0.03
plant:
  phase_source: stream
  heel_strike_from: trigger
