# The paper's phase-portrait baseline (phi & dphi/dt), parameters per mode from the mean thigh profile,
# procedure of the authors' code (MPV_modified, Utils/Algo.py): backward difference, phase anchored at the
# heel-strike angle (anchor=heel_strike). Unlike the authors, the difference is low-passed causally
# (cutoff_hz; estimator.cutoff_hz=inf = their raw difference). Equations and sources: src/gaitexp/estimators/atan2.py.
defaults:
  - /schema/estimator/atan2_dot@_here_
  - _self_
