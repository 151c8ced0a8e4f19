description: |
  The most accurate labelled configuration (+experiment=best: piecewise_sigmoid fused with the
  time since heel strike in smoother=kalman_fused) against the stride-time baseline
  (time_based + kalman_adaptive) and the thigh model with the adaptive smoother
  (piecewise_sigmoid + kalman_adaptive), leave-one-subject-out, 5 steady modes + 8 transitions.
  Run on the real data: gaitexp-pipeline run best_vs_time_based dataset=tidy dataset.root=../shared/data/real
  Results and reading: docs/results/accuracy_by_mode.md.
overrides:
  - evaluation=loso
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  - {label: best, overrides: [+experiment=best]}
  - {label: time_based_kalman_adaptive, overrides: [estimator=time_based, smoother=kalman_adaptive]}
  - {label: piecewise_sigmoid_kalman_adaptive, overrides: [estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: compare, name: best_s_tilde, signal: s_tilde, metrics: [RMSE], title: "Best vs time-based: s̃ RMSE per mode (LOSO)"}
  - {kind: compare, name: best_s_tilde_circ, signal: s_tilde, metrics: [RMSE_circ], figure: false, title: "Best vs time-based: circular s̃ RMSE per mode (LOSO)"}
