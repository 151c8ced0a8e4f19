defaults:
  - base_loso
  - _self_
