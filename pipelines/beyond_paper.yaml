description: |
  Beyond the paper - more estimators (time_based, piecewise_online, adaptive_oscillator),
  the improved smoother (kalman_adaptive) and leave-one-subject-out evaluation.
overrides:
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  - {label: paper_in_sample, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=in_sample]}
  - {label: paper_loso, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=loso]}
  - {label: kalman_adaptive_loso, overrides: [estimator=piecewise_sigmoid, smoother=kalman_adaptive, evaluation=loso]}
  - {label: piecewise_online_loso, overrides: [estimator=piecewise_online, smoother=kalman, evaluation=loso]}
  - {label: time_based_loso, overrides: [estimator=time_based, smoother=kalman, evaluation=loso]}
  - {label: adaptive_oscillator_loso, overrides: [estimator=adaptive_oscillator, smoother=kalman, evaluation=loso]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: compare, name: beyond_s_tilde, signal: s_tilde, metrics: [RMSE], title: "Beyond the paper: s̃ RMSE per mode"}
  - {kind: compare, name: beyond_s_tilde_me, signal: s_tilde, metrics: [ME], figure: false, title: "Beyond the paper: s̃ mean error per mode"}
  - {kind: compare, name: beyond_knee, signal: knee, metrics: [RMSE], figure: false, title: "Beyond the paper: knee virtual constraint RMSE"}
