# Heel strike = impact peak of the foot/shank vertical acceleration (trial column foot_acc_up_mps2),
# gated by the thigh (after its late-swing maximum) to reject the toe-off peak; causal apart from
# the peak_window_s look-ahead of mark=peak. See gaitexp.segmentation.foot_acc.
defaults:
  - /schema/segmentation/foot_acc@_here_
  - _self_
