# Score whole recordings (steady strides and transitions together, as they come) with no mode
# label given to estimator/smoother/controller unless that component is model_by=mode (the
# oracle). Pooled rows `steady` and `transitions` are added to metrics.parquet.
#   evaluation=continuous evaluation.folds=loso
defaults:
  - /schema/evaluation/continuous@_here_
  - _self_
