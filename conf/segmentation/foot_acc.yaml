# Heel strike = impact peak of the foot/shank vertical acceleration (trial column foot_acc_up_mps2),
# gated by the thigh (after its late-swing maximum) to reject the toe-off peak; causal apart from
# the peak_window_s look-ahead of mark=peak. See gaitexp.segmentation.foot_acc.
defaults:
  - base_foot_acc
  - _self_
threshold_mps2: 13.5
refractory_s: 0.4
mark: peak
peak_window_s: 0.03
gate: thigh_peak
after_s: 0.4
min_swing_deg: 15.0
gate_drop_deg: 1.0
top_frac: 0.9
fallback: null
