description: |
  The three jobs of best_vs_time_based on AB01-AB03 only, leave-one-subject-out within those
  three (3 folds): the comparison with fewer training subjects. (+experiment=best's values are
  chosen by nested CV on AB01-AB06: docs/results/generalisation.md.)
  Run on the real data: gaitexp-pipeline run best_vs_time_based_tuning_subjects dataset=tidy dataset.root=../shared/data/real
  Results and reading: docs/results/accuracy_by_mode.md.
datasets: [tidy, camargo2021]  # the real subjects AB01-AB03 (run all skips it on the synthetic default)
overrides:
  - evaluation=loso
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
  - dataset.subjects=[AB01,AB02,AB03]
jobs:
  - {label: best, overrides: [+experiment=best]}
  - {label: time_based_kalman_adaptive, overrides: [estimator=time_based, smoother=kalman_adaptive]}
  - {label: piecewise_sigmoid_kalman_adaptive, overrides: [estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: compare, name: tuning_subjects_s_tilde, signal: s_tilde, metrics: [RMSE], paper_ref: false, figure: false, title: "Best vs time-based on the tuning subjects AB01-AB03 (LOSO within them): s̃ RMSE per mode"}
