# Fit every stage on another dataset, score the job's dataset (one fold, named by the training set):
#   evaluation=transfer evaluation.train_root=../shared/data/real/hipexo      (a tidy folder)
#   evaluation=transfer evaluation.train_dataset=synthetic                     (the embedded generator)
# missing_modes: error (a scored mode the training set lacks stops the job) | drop (score shared modes only)
defaults:
  - /schema/evaluation/transfer@_here_
  - _self_
