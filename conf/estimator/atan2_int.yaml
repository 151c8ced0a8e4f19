# The paper's phase-portrait baseline (phi & int phi), parameters per mode from the mean thigh profile.
defaults:
  - base_atan2_int
  - _self_
