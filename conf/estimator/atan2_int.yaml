# The paper's phase-portrait baseline (phi & int phi), parameters per mode from the mean thigh profile,
# procedure of the authors' code (MPV_modified, Utils/Algo.py): the integrand is phi minus the profile's
# cycle mean (integral_center=mean; `none` = raw angle, not the authors' procedure), phase anchored at the
# heel-strike angle (anchor=heel_strike; `profile` = the mean profile's angle at s = 0).
# Equations, sources and deliberate differences: src/gaitexp/estimators/atan2.py.
defaults:
  - /schema/estimator/atan2_int@_here_
  - _self_
