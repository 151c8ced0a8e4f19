description: |
  Does accuracy generalise? The paper's method (piecewise_sigmoid + kalman), the two baselines
  (time_based + kalman_adaptive, piecewise_sigmoid + kalman_adaptive) and +experiment=best, each
  in-sample, leave-one-subject-out and fitted on another dataset (evaluation=transfer): HipExo ->
  Xsens, Xsens -> HipExo (LW only, the one mode both have) and the synthetic generator -> each real
  set. One folder holds both sets (dataset.root=../shared/data/real: hipexo/ and xsens/).
  Run on the real data: gaitexp-pipeline run generalisation dataset=tidy dataset.root=../shared/data/real
  Results and reading: docs/results/generalisation.md.
datasets: [tidy]  # needs the hipexo/ and xsens/ folders of ../shared/data/real
# (++dataset.pattern: the jobs pick their folder; ++ lets the job list compose on any default dataset)
overrides:
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  - {label: 'paper,hipexo_in_sample', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=in_sample]}
  - {label: 'time_based_kalman_adaptive,hipexo_in_sample', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=in_sample, estimator=time_based, smoother=kalman_adaptive]}
  - {label: 'piecewise_sigmoid_kalman_adaptive,hipexo_in_sample', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=in_sample, estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: 'best,hipexo_in_sample', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=in_sample, +experiment=best]}
  - {label: 'paper,hipexo_loso', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=loso]}
  - {label: 'time_based_kalman_adaptive,hipexo_loso', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=loso, estimator=time_based, smoother=kalman_adaptive]}
  - {label: 'piecewise_sigmoid_kalman_adaptive,hipexo_loso', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=loso, estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: 'best,hipexo_loso', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=loso, +experiment=best]}
  - {label: 'paper,xsens_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=xsens/*.parquet', evaluation.missing_modes=drop]}
  - {label: 'time_based_kalman_adaptive,xsens_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=xsens/*.parquet', evaluation.missing_modes=drop, estimator=time_based, smoother=kalman_adaptive]}
  - {label: 'piecewise_sigmoid_kalman_adaptive,xsens_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=xsens/*.parquet', evaluation.missing_modes=drop, estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: 'best,xsens_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=xsens/*.parquet', evaluation.missing_modes=drop, +experiment=best]}
  - {label: 'paper,synthetic_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic]}
  - {label: 'time_based_kalman_adaptive,synthetic_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic, estimator=time_based, smoother=kalman_adaptive]}
  - {label: 'piecewise_sigmoid_kalman_adaptive,synthetic_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic, estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: 'best,synthetic_to_hipexo', overrides: ['++dataset.pattern=hipexo/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic, +experiment=best]}
  - {label: 'paper,xsens_in_sample', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=in_sample]}
  - {label: 'time_based_kalman_adaptive,xsens_in_sample', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=in_sample, estimator=time_based, smoother=kalman_adaptive]}
  - {label: 'piecewise_sigmoid_kalman_adaptive,xsens_in_sample', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=in_sample, estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: 'best,xsens_in_sample', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=in_sample, +experiment=best]}
  - {label: 'paper,hipexo_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=hipexo/*.parquet']}
  - {label: 'time_based_kalman_adaptive,hipexo_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=hipexo/*.parquet', estimator=time_based, smoother=kalman_adaptive]}
  - {label: 'piecewise_sigmoid_kalman_adaptive,hipexo_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=hipexo/*.parquet', estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: 'best,hipexo_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, 'evaluation.train_root=${oc.select:dataset.root,../shared/data/real}', 'evaluation.train_pattern=hipexo/*.parquet', +experiment=best]}
  - {label: 'paper,synthetic_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic]}
  - {label: 'time_based_kalman_adaptive,synthetic_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic, estimator=time_based, smoother=kalman_adaptive]}
  - {label: 'piecewise_sigmoid_kalman_adaptive,synthetic_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic, estimator=piecewise_sigmoid, smoother=kalman_adaptive]}
  - {label: 'best,synthetic_to_xsens', overrides: ['++dataset.pattern=xsens/*.parquet', evaluation=transfer, evaluation.train_dataset=synthetic, +experiment=best]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:  # pooled: every job; per mode: the HipExo-scored jobs with 13 modes (the Xsens ones are LW only, in pooled)
  - {kind: summary, name: pooled, title: "s̃ RMSE pooled over the scored strides; columns: test set and protocol (Xsens and xsens_to_hipexo: LW only)", labels: {paper: paper (piecewise_sigmoid + kalman)}, row_title: method}
  - {kind: compare, name: hipexo_in_sample, jobs: ['paper,hipexo_in_sample', 'time_based_kalman_adaptive,hipexo_in_sample', 'piecewise_sigmoid_kalman_adaptive,hipexo_in_sample', 'best,hipexo_in_sample'], signal: s_tilde, metrics: [RMSE], paper_ref: false, figure: false, title: "hipexo in sample: s̃ RMSE per mode"}
  - {kind: compare, name: hipexo_loso, jobs: ['paper,hipexo_loso', 'time_based_kalman_adaptive,hipexo_loso', 'piecewise_sigmoid_kalman_adaptive,hipexo_loso', 'best,hipexo_loso'], signal: s_tilde, metrics: [RMSE], paper_ref: false, figure: false, title: "hipexo loso: s̃ RMSE per mode"}
  - {kind: compare, name: synthetic_to_hipexo, jobs: ['paper,synthetic_to_hipexo', 'time_based_kalman_adaptive,synthetic_to_hipexo', 'piecewise_sigmoid_kalman_adaptive,synthetic_to_hipexo', 'best,synthetic_to_hipexo'], signal: s_tilde, metrics: [RMSE], paper_ref: false, figure: false, title: "synthetic to hipexo: s̃ RMSE per mode"}
