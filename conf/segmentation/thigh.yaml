# Heel strikes from the thigh angle alone (no foot sensor): thigh swing maximum + delay_s,
# causal (never before the maximum is confirmed by a drop of drop_deg). See gaitexp.segmentation.thigh.
defaults:
  - base_thigh
  - _self_
