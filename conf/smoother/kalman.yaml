defaults:
  - base_kalman
  - _self_
