defaults:
  - /schema/tracking/mlflow@_here_
  - _self_
experiment: ${name}  # the MLflow experiment follows the run name
# uri: sqlite:///DIR/mlflow.db | http://host:port   (default: sqlite:///outputs/mlflow.db)
# artifacts: null   # folder/URI for a new experiment's artifacts; default DIR/mlartifacts beside a SQLite store
# log_traces: true  # also log traces.parquet (~15-25 MB per 10^6 samples); false keeps it in the job folder only
# sqlite_journal: wal  # a fresh SQLite store's journal: wal (write-ahead log) | delete (SQLite's default; network filesystems get it)
# writer: auto  # basic-launcher multirun: MLflow runs logged by a forked process of their own where it can be forked (docs/sweeps.md) | process | inline
