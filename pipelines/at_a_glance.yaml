description: |
  Results at a glance (the README's results table) - the leading labelled configurations and
  the paper's, smoothed-phase s̃ RMSE pooled over the 5 steady modes and 8 transitions,
  in-sample (the paper's protocol) and leave-one-subject-out.
  Real data: gaitexp-pipeline run at_a_glance dataset=tidy dataset.root=../shared/data/real --publish docs/results/tables
overrides:
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
sweep:
  evaluation: [in_sample, loso]
jobs:
  - {label: best, overrides: [+experiment=best]}
  - {label: piecewise_sigmoid+kalman_adaptive, overrides: [estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: piecewise_sigmoid+kalman, overrides: [estimator=piecewise_sigmoid, smoother=kalman]}
  - {label: time_based+kalman_adaptive, overrides: [estimator=time_based, smoother=kalman_adaptive]}
  - {label: time_based, overrides: [estimator=time_based, smoother=none]}
  - {label: atan2_int+kalman, overrides: [estimator=atan2_int, smoother=kalman]}
  - {label: atan2_dot+kalman, overrides: [estimator=atan2_dot, smoother=kalman]}
outs:
  - kind: summary
    name: at_a_glance
    title: s̃ RMSE (% of the cycle), pooled over every scored mode
    labels:
      best: "`+experiment=best` (walker-calibrated piecewise_sigmoid + kalman_fused)"
      piecewise_sigmoid+kalman_adaptive: "`piecewise_sigmoid` + `kalman_adaptive`"
      piecewise_sigmoid+kalman: "`piecewise_sigmoid` + `kalman` (the paper's)"
      time_based+kalman_adaptive: "`time_based` + `kalman_adaptive`"
      time_based: "`time_based`, no smoother"
      atan2_int+kalman: "`atan2_int` (φ & ∫φ) + `kalman`"
      atan2_dot+kalman: "`atan2_dot` (φ & φ̇) + `kalman`"
