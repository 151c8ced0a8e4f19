# Recorded heel-strike flags, used for both the true phase and the estimator resets.
defaults:
  - /schema/segmentation/events@_here_
  - _self_
