defaults:
  - base_virtual_constraint
  - _self_
