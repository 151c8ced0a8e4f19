# Phase = time since heel strike / mean of the previous n_strides strides (training prior without history).
defaults:
  - base_time_based
  - _self_
