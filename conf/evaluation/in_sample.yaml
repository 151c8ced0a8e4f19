defaults:
  - /schema/evaluation/in_sample@_here_
  - _self_
