description: |
  The fusion of +experiment=best without any label: piecewise_online (self-calibrating, one
  global model) with smoother=kalman_fused vs with kalman_adaptive, model_by=global for every
  component, leave-one-subject-out, 5 steady modes + 8 transitions; the smoother scales are the
  ones chosen for +experiment=best, unchanged. The labelled stride-time baseline
  (time_based + kalman_adaptive) for reference.
  Run on the real data: gaitexp-pipeline run best_label_free dataset=tidy dataset.root=../shared/data/real
  Results and reading: docs/results/accuracy_by_mode.md.
overrides:
  - evaluation=loso
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  - {label: piecewise_online_kalman_fused, overrides: [+experiment=best, estimator=piecewise_online, model_by=global]}
  - {label: piecewise_online_kalman_adaptive, overrides: [estimator=piecewise_online, smoother=kalman_adaptive, model_by=global]}
  - {label: time_based_kalman_adaptive_labelled, overrides: [estimator=time_based, smoother=kalman_adaptive]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: compare, name: label_free_s_tilde, signal: s_tilde, metrics: [RMSE], paper_ref: false, figure: false, title: "Label-free fusion: piecewise_online with kalman_fused vs kalman_adaptive (model_by=global), s̃ RMSE per mode (LOSO)"}
