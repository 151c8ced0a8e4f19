description: |
  Label-free phase estimation: the self-calibrating piecewise_online (never told the mode)
  against one global piecewise_sigmoid fit (model_by=global), the per-mode fit picked by the
  true label (model_by=mode, the oracle) and time_based, all with kalman_adaptive, scored on
  whole recordings (evaluation=continuous: every valid stride, transitions included), fitted
  in-sample and leave-one-subject-out.
  Real data: gaitexp-pipeline run label_free_estimation dataset=tidy dataset.root=../shared/data/real --publish docs/results/tables
  Results and reading: docs/results/label_free_estimation.md.
overrides:
  - evaluation=continuous
  - smoother=kalman_adaptive
sweep:
  evaluation.folds: [in_sample, loso]
jobs:
  - {label: piecewise_online, overrides: [estimator=piecewise_online, model_by=global]}
  - {label: global, overrides: [estimator=piecewise_sigmoid, model_by=global]}
  - {label: oracle, overrides: [estimator=piecewise_sigmoid, model_by=mode]}
  - {label: time_based, overrides: [estimator=time_based, model_by=global]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - kind: summary
    name: pooled_s_tilde
    title: "Label-free vs labelled, continuous scoring, kalman_adaptive: s̃ RMSE (% of the cycle) over every valid stride"
    row_title: estimator
    labels: &methods
      piecewise_online: "`piecewise_online` (no label, re-calibrates)"
      global: "`piecewise_sigmoid` `model_by=global` (one fit, no label)"
      oracle: "`piecewise_sigmoid` `model_by=mode` (per-mode fit, true label: the oracle)"
      time_based: "`time_based` (no label)"
  - {kind: summary, name: pooled_s_tilde_steady, mode: steady, row_title: estimator, labels: *methods,
     title: "Steady strides only (LW, RA, RD, SA, SD)"}
  - {kind: summary, name: pooled_s_tilde_transitions, mode: transitions, row_title: estimator, labels: *methods,
     title: "Transition strides only (the 8 labelled transitions, `transition`, RA-SD)"}
  - {kind: summary, name: pooled_s_hat, signal: s_hat, row_title: estimator, labels: *methods,
     title: "Estimator alone, before the smoother"}
  - kind: compare
    name: per_mode_s_tilde_loso
    jobs: ["piecewise_online,loso", "global,loso", "oracle,loso", "time_based,loso"]
    signal: s_tilde
    metrics: [RMSE]
    paper_ref: false
    figure: false
    modes: [steady, transitions, LW, RA, RD, SA, SD, LW-RA, RA-LW, LW-RD, RD-LW, LW-SA, SA-LW, LW-SD, SD-LW]
    title: "Per label, leave-one-subject-out, kalman_adaptive: s̃ RMSE"
  - kind: compare
    name: per_mode_s_hat_loso
    jobs: ["piecewise_online,loso", "global,loso", "oracle,loso", "time_based,loso"]
    signal: s_hat
    metrics: [RMSE]
    paper_ref: false
    figure: false
    modes: [steady, transitions, LW, RA, RD, SA, SD, LW-RA, RA-LW, LW-RD, RD-LW, LW-SA, SA-LW, LW-SD, SD-LW]
    title: "Per label, leave-one-subject-out: ŝ RMSE (estimator alone)"
