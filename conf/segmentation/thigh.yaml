# Heel strikes from the thigh angle alone (no foot sensor): thigh swing maximum + a delay that
# shrinks with the swing (delay_s at ref_swing_deg, -delay_s_per_deg per deg), or earlier where
# the thigh turns up again after its retraction (turn_deg); causal (never before the maximum is
# confirmed by a drop of drop_deg). The peak time the restart anchor reads (since_max_s) is the
# maximum shifted by the peak's shape (peak_offset_s + peak_*_gain x fall/rise times; all 0: the
# maximum's first sample). stance_bump_swing_deg > 0 (default off) ignores a small-swing maximum early in
# the running stride (stair descent's stance flexion); delay_max_s > 0 caps the delay. +experiment=realtime
# turns both on (conf/trigger_settings/thigh_realtime.yaml). See gaitexp.segmentation.thigh.
defaults:
  - /schema/segmentation/thigh@_here_
  - _self_
