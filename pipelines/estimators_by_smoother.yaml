description: |
  The phase estimators with the paper's Kalman smoother and with kalman_adaptive,
  leave-one-subject-out, on the 5 steady modes and the 8 labelled transitions: estimator x
  smoother grid of pooled s̃ RMSE and the per-mode s̃ RMSE of each combination (the estimator
  alone, ŝ, in the last column).
  Real data: gaitexp-pipeline run estimators_by_smoother dataset=tidy dataset.root=../shared/data/real --publish docs/results/tables
  Synthetic default: gaitexp-pipeline run estimators_by_smoother
  Results and reading: docs/results/estimators_by_smoother.md.
overrides:
  - evaluation=loso
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
sweep:
  estimator: [piecewise_sigmoid, time_based, atan2_int, atan2_dot]
  smoother: [kalman, kalman_adaptive]
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - kind: summary
    name: grid_s_tilde
    title: "Estimator x smoother, leave-one-subject-out: s̃ RMSE (% of the cycle) pooled over the 5 steady modes + 8 transitions"
    row_title: estimator
    labels: &estimators
      estimator=piecewise_sigmoid: "`piecewise_sigmoid` (the paper's)"
      estimator=time_based: "`time_based`"
      estimator=atan2_int: "`atan2_int` (φ & ∫φ)"
      estimator=atan2_dot: "`atan2_dot` (φ & φ̇)"
  - kind: summary
    name: grid_s_tilde_circ
    title: "Estimator x smoother, leave-one-subject-out: circular s̃ RMSE (error wrapped into ±50 %)"
    metric: RMSE_circ
    row_title: estimator
    labels: *estimators
  - kind: columns
    name: per_mode_s_tilde
    title: "Every combination per mode, leave-one-subject-out, sorted by pooled s̃ RMSE"
    row_title: "estimator, smoother"
    sort: true
    columns: [all, LW, RA, RD, SA, SD, LW-RA, RA-LW, LW-RD, RD-LW, LW-SA, SA-LW, LW-SD, SD-LW,
              {metric: RMSE_circ, mode: all, head: all circ}, {signal: s_hat, mode: all, head: "ŝ all"}]
