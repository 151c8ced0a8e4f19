# Phase = time since heel strike / mean of the previous n_strides strides (training prior without history).
defaults:
  - /schema/estimator/time_based@_here_
  - _self_
