description: |
  The phase-portrait baselines (atan2_int = phi & int phi, atan2_dot = phi & dphi/dt) as the
  authors' code runs them (mean-centred integral, heel-strike anchor) next to the raw-integral
  variant, the mean-profile anchor and the unfiltered derivative, without and with the Kalman
  smoother, leave-one-subject-out; the paper's method with the Kalman smoother for reference.
  Results and reading: docs/results/phase_portrait_baselines.md.
overrides:
  - evaluation=loso
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  - {label: int_raw_none, overrides: [estimator=atan2_int, estimator.integral_center=none, smoother=none]}
  - {label: int_none, overrides: [estimator=atan2_int, smoother=none]}
  - {label: int_profile_anchor_none, overrides: [estimator=atan2_int, estimator.anchor=profile, smoother=none]}
  - {label: dot_none, overrides: [estimator=atan2_dot, smoother=none]}
  - {label: dot_profile_anchor_none, overrides: [estimator=atan2_dot, estimator.anchor=profile, smoother=none]}
  - {label: dot_rawdiff_none, overrides: [estimator=atan2_dot, estimator.cutoff_hz=inf, smoother=none]}
  - {label: int_raw_kalman, overrides: [estimator=atan2_int, estimator.integral_center=none, smoother=kalman]}
  - {label: int_kalman, overrides: [estimator=atan2_int, smoother=kalman]}
  - {label: dot_kalman, overrides: [estimator=atan2_dot, smoother=kalman]}
  - {label: dot_profile_anchor_kalman, overrides: [estimator=atan2_dot, estimator.anchor=profile, smoother=kalman]}
  - {label: int_profile_anchor_kalman, overrides: [estimator=atan2_int, estimator.anchor=profile, smoother=kalman]}
  - {label: dot_rawdiff_kalman, overrides: [estimator=atan2_dot, estimator.cutoff_hz=inf, smoother=kalman]}
  - {label: piecewise_sigmoid_kalman, overrides: [estimator=piecewise_sigmoid, smoother=kalman]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: compare, name: portrait_s_hat, signal: s_hat, metrics: [RMSE], title: "Phase-portrait baselines: ŝ RMSE per mode (LOSO)"}
  - {kind: compare, name: portrait_s_tilde, signal: s_tilde, metrics: [RMSE], title: "Phase-portrait baselines: s̃ RMSE per mode (LOSO)"}
