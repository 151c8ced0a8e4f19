# Heel strike = rising crossing of the foot/shank vertical acceleration (trial column foot_acc_up_mps2),
# gated by the thigh (after its late-swing maximum) to reject the toe-off impact; causal (its streaming
# twin is what +experiment=realtime runs) unless mark=peak or gate=thigh_max. See gaitexp.segmentation.foot_acc.
defaults:
  - base_foot_acc
  - _self_
