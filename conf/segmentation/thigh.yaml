# Heel strikes from the thigh angle alone (no foot sensor): thigh swing maximum + delay_s,
# causal (never before the maximum is confirmed by a drop of drop_deg). See gaitexp.segmentation.thigh.
defaults:
  - base_thigh
  - _self_
min_swing_deg: 15.0
drop_deg: 2.0
delay_s: 0.14
refractory_s: 0.4
causal: true
lowpass_hz: null
