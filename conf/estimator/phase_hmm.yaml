# Phase as a hidden state filtered from the thigh alone: a forward filter over 100 phase bins x
# 5 cadence levels, the thigh angle and velocity's likelihood per bin from the training cycles.
# Needs no heel strike (use it with smoother=none); see src/gaitexp/estimators/phase_hmm.py.
defaults:
  - /schema/estimator/phase_hmm@_here_
  - _self_
