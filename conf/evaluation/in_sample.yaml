defaults:
  - base_in_sample
  - _self_
