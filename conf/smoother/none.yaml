defaults:
  - /schema/smoother/none@_here_
  - _self_
