defaults:
  - /schema/evaluation/loso@_here_
  - _self_
