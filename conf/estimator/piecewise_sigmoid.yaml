defaults:
  - /schema/estimator/piecewise_sigmoid@_here_
  - _self_
