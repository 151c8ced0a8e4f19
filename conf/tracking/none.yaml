defaults:
  - /schema/tracking/none@_here_
  - _self_
experiment: ${name}  # the MLflow experiment follows the run name
