# Virtual constraints (cubic splines over phase) tracked by the paper's PD current law
#   i = Kp (alpha_d - alpha) + Kd (alpha_d_dot - alpha_dot), alpha_d_dot = g'(s~) x phase rate
# held for control_period_s (0.03 s in the paper's prosthesis experiment). See gaitexp.control.pd.
defaults:
  - base_virtual_constraint_pd
  - _self_
periodic_tol_deg: 3.0
model_by: mode
control_period_s: 0.03
velocity_cutoff_hz: 50.0
knee:
  kp_a_per_deg: 1.0
  kd_a_s_per_deg: 0.07
  current_limit_a: 15.0
ankle:
  kp_a_per_deg: 0.12
  kd_a_s_per_deg: 0.008
  current_limit_a: 15.0
