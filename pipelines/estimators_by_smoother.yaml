description: |
  Every phase estimator with every smoother, leave-one-subject-out, on the 5 steady modes and
  the 8 labelled transitions: estimator x smoother grid of pooled s̃ RMSE, the per-mode s̃ RMSE
  of each combination, and the 3-stage (retraction) vs 2-stage piecewise model per phase bin.
  Real data: gaitexp-pipeline run estimators_by_smoother dataset=tidy dataset.root=../shared/data/real --publish docs/results/tables
  Synthetic default: gaitexp-pipeline run estimators_by_smoother
  Results and reading: docs/results/estimators_by_smoother.md.
overrides:
  - evaluation=loso
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
sweep:
  smoother: [none, kalman, kalman_adaptive]
jobs:
  - {label: piecewise_sigmoid, overrides: [estimator=piecewise_sigmoid]}
  - {label: piecewise_sigmoid_2stage, overrides: [estimator=piecewise_sigmoid, estimator.retraction=false]}
  - {label: time_based, overrides: [estimator=time_based]}
  - {label: adaptive_oscillator, overrides: [estimator=adaptive_oscillator]}
  - {label: atan2_int, overrides: [estimator=atan2_int]}
  - {label: atan2_dot, overrides: [estimator=atan2_dot]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - kind: summary
    name: grid_s_tilde
    title: "Estimator x smoother, leave-one-subject-out: s̃ RMSE (% of the cycle) pooled over the 5 steady modes + 8 transitions"
    row_title: estimator
    labels: &estimators
      piecewise_sigmoid: "`piecewise_sigmoid` (3 stages, the paper's)"
      piecewise_sigmoid_2stage: "`piecewise_sigmoid` `retraction=false` (2 stages)"
      time_based: "`time_based`"
      adaptive_oscillator: "`adaptive_oscillator`"
      atan2_int: "`atan2_int` (φ & ∫φ)"
      atan2_dot: "`atan2_dot` (φ & φ̇)"
  - kind: summary
    name: grid_s_tilde_circ
    title: "Estimator x smoother, leave-one-subject-out: circular s̃ RMSE (error wrapped into ±50 %)"
    metric: RMSE_circ
    row_title: estimator
    labels: *estimators
  - kind: columns
    name: per_mode_s_tilde
    title: "Every combination per mode, leave-one-subject-out, sorted by pooled s̃ RMSE"
    row_title: "estimator,smoother"
    sort: true
    columns: [all, LW, RA, RD, SA, SD, LW-RA, RA-LW, LW-RD, RD-LW, LW-SA, SA-LW, LW-SD, SD-LW,
              {metric: RMSE_circ, mode: all, head: all circ}, {signal: s_hat, mode: all, head: "ŝ all"}]
  - kind: ablation
    name: retraction
    jobs: ["piecewise_sigmoid,kalman_adaptive", "piecewise_sigmoid_2stage,kalman_adaptive"]
    modes: [LW, RA, RD, SA, SD, LW-RA, RA-LW, LW-RD, RD-LW, LW-SA, SA-LW, LW-SD, SD-LW]
    title: "3-stage vs 2-stage piecewise_sigmoid (+ kalman_adaptive) per mode, s̃, leave-one-subject-out"
    title_bins: "3-stage vs 2-stage piecewise_sigmoid (+ kalman_adaptive) per true-phase bin, s̃, leave-one-subject-out"
