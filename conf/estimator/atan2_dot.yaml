# The paper's phase-portrait baseline (phi & dphi/dt), parameters per mode from the mean thigh profile.
defaults:
  - base_atan2_dot
  - _self_
