# Recorded heel-strike flags, used for both the true phase and the estimator resets.
defaults:
  - base_events
  - _self_
