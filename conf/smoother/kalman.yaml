defaults:
  - /schema/smoother/kalman@_here_
  - _self_
