# Virtual constraints (cubic splines over phase) tracked by the paper's PD current law
#   i = Kp (alpha_d - alpha) + Kd (alpha_d_dot - alpha_dot), alpha_d_dot = g'(s~) x phase rate
# held for control_period_s (0.03 s in the paper's prosthesis experiment). See gaitexp.control.pd.
defaults:
  - /schema/controller/virtual_constraint_pd@_here_
  - _self_
