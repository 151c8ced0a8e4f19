defaults:
  - base_mlflow
  - _self_
experiment: ${name}  # the MLflow experiment follows the run name
