defaults:
  - /schema/plant/none@_here_
  - _self_
