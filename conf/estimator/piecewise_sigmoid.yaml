defaults:
  - base_piecewise_sigmoid
  - _self_
