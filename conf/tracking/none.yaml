defaults:
  - base_none
  - _self_
experiment: ${name}  # the MLflow experiment follows the run name
