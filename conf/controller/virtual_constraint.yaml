defaults:
  - /schema/controller/virtual_constraint@_here_
  - _self_
